// Bus-load arithmetic against the reference figures (canopen-rt.md section 2).
#include "kr210/can_backend/busload.hpp"

#include <gtest/gtest.h>

#include <vector>

using namespace kr210::can_backend;

TEST(Busload, ClassicalFrameBitsMatchReference) {
  EXPECT_EQ(classical_frame_bits(0, Stuffing::worst_case), 55u);
  EXPECT_EQ(classical_frame_bits(1, Stuffing::worst_case), 65u);
  EXPECT_EQ(classical_frame_bits(6, Stuffing::worst_case), 115u);
  EXPECT_EQ(classical_frame_bits(8, Stuffing::worst_case), 135u);
  EXPECT_EQ(classical_frame_bits(8, Stuffing::none), 111u);
}

TEST(Busload, ReferenceTableClassical1Mbit) {
  const BusTiming classic{1e6, 0.0};
  // 2 PDO / axis (cw+pos / sw+pos), 6 B: 1435 bits.
  const std::vector<CycleFrame> two{{"SYNC", 0, 1}, {"RPDO1", 6, 6}, {"TPDO1", 6, 6}};
  const BusloadResult r250 = busload(two, 250.0, classic);
  EXPECT_EQ(r250.bits_per_cycle, 1435u);
  EXPECT_EQ(r250.frames_per_cycle, 13);
  EXPECT_NEAR(r250.load, 0.35875, 1e-9);
  EXPECT_FALSE(r250.warning);
  const BusloadResult r500 = busload(two, 500.0, classic);
  EXPECT_NEAR(r500.load, 0.7175, 1e-9);
  EXPECT_TRUE(r500.warning);
  EXPECT_TRUE(r500.fits);
  const BusloadResult r1k = busload(two, 1000.0, classic);
  EXPECT_FALSE(r1k.fits);
  EXPECT_EQ(busload(two, 250.0, classic, Stuffing::none).bits_per_cycle, 1187u);
  // 3 PDO / axis, 6 B: 2125; 8 B: 2485.
  const std::vector<CycleFrame> three6{{"SYNC", 0, 1}, {"PDO", 6, 18}};
  EXPECT_EQ(busload(three6, 250.0, classic).bits_per_cycle, 2125u);
  const std::vector<CycleFrame> three8{{"SYNC", 0, 1}, {"PDO", 8, 18}};
  const BusloadResult r = busload(three8, 500.0, classic);
  EXPECT_EQ(r.bits_per_cycle, 2485u);
  EXPECT_NEAR(r.load, 1.2425, 1e-9);
  EXPECT_FALSE(r.fits);
}

TEST(Busload, FdEstimatesMatchReference) {
  // SYNC + one 64 B master PDO + 6 x 12 B drive PDOs: ~600 us at 1/5, ~1.09 ms at 1/2 Mbit/s.
  const std::vector<CycleFrame> shared{{"SYNC", 0, 1}, {"MPDO", 64, 1}, {"TPDO", 12, 6}};
  const BusloadResult r5 = busload(shared, 1000.0, BusTiming{1e6, 5e6});
  EXPECT_NEAR(r5.bus_time_per_cycle_s * 1e6, 600.0, 10.0);
  EXPECT_NEAR(r5.load, 0.60, 0.01);
  const BusloadResult r2 = busload(shared, 500.0, BusTiming{1e6, 2e6});
  EXPECT_NEAR(r2.bus_time_per_cycle_s * 1e6, 1090.0, 10.0);
  EXPECT_NEAR(r2.load, 0.54, 0.01);
  EXPECT_FALSE(busload(shared, 1000.0, BusTiming{1e6, 2e6}).fits);
  // One 12 B RPDO per drive instead: 816 us at 1/5, 1.38 ms at 1/2.
  const std::vector<CycleFrame> per_drive{{"SYNC", 0, 1}, {"RPDO", 12, 6}, {"TPDO", 12, 6}};
  EXPECT_NEAR(busload(per_drive, 1000.0, BusTiming{1e6, 5e6}).bus_time_per_cycle_s * 1e6, 816.0,
              2.0);
  EXPECT_NEAR(busload(per_drive, 1000.0, BusTiming{1e6, 2e6}).bus_time_per_cycle_s * 1e6, 1380.0,
              5.0);
}

TEST(Busload, FdFrameBitsPhasesAndCrcLength) {
  const FdFrameBits b12 = fd_frame_bits(12, true, Stuffing::worst_case);
  EXPECT_EQ(b12.nominal, 34u);
  EXPECT_EQ(b12.data, 1u + 4 + 96 + 25 + 4 + 17 + 6);
  const FdFrameBits b20 = fd_frame_bits(20, true, Stuffing::none);
  EXPECT_EQ(b20.data, 1u + 4 + 160 + 4 + 21 + 7);  // CRC-21 above 16 bytes
  EXPECT_EQ(fd_frame_bits(9, true, Stuffing::none).data,
            fd_frame_bits(12, true, Stuffing::none).data);  // padded to 12
  const FdFrameBits no_brs = fd_frame_bits(12, false, Stuffing::worst_case);
  EXPECT_EQ(no_brs.data, 0u);
  EXPECT_EQ(no_brs.nominal, b12.nominal + b12.data);
}

TEST(Busload, ShippedConfigCycle) {
  const auto config = kr210::config::load_can_config(kr210::config::default_can_config_path());
  const auto frames = cycle_frames(config);
  ASSERT_EQ(frames.size(), 4u);  // SYNC, RPDO1, TPDO1, TPDO2
  EXPECT_EQ(frames[1].payload, 6u);
  EXPECT_EQ(frames[3].payload, 4u);
  const BusloadResult r = busload(config);
  // 55 + 6 * (115 + 115 + 95)
  EXPECT_EQ(r.bits_per_cycle, 2005u);
  EXPECT_EQ(r.frames_per_cycle, 19);
  EXPECT_NEAR(r.load, 2005.0 / 4000.0, 1e-12);
  EXPECT_TRUE(r.fits);
}

TEST(Busload, RejectsImpossibleInputs) {
  const std::vector<CycleFrame> big{{"X", 12, 1}};
  EXPECT_THROW((void)busload(big, 250.0, BusTiming{1e6, 0.0}), std::invalid_argument);
  EXPECT_NO_THROW((void)busload(big, 250.0, BusTiming{1e6, 5e6}));
  EXPECT_THROW((void)busload(big, 0.0, BusTiming{1e6, 5e6}), std::invalid_argument);
}
