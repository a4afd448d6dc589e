// CANopen codec, CiA 402 state machine and drive emulator costs per call (the cyclic path).
#include "kr210/can_backend/canopen.hpp"
#include "kr210/can_backend/cia402.hpp"
#include "kr210/can_backend/drive_emulator.hpp"
#include "kr210/can_backend/units.hpp"

#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <vector>

namespace {

namespace cb = kr210::can_backend;
namespace co = kr210::can_backend::canopen;

co::PdoMapping rpdo_map() {
  co::PdoMapping m;
  (void)m.add(0x6040, 0, 16);
  (void)m.add(0x607A, 0, 32);
  return m;
}

void BM_CanEncodeRpdo(benchmark::State& state) {
  const co::PdoMapping map = rpdo_map();
  co::PdoValues v{};
  cb::Frame f;
  std::uint32_t target = 0;
  for (auto _ : state) {
    v[0] = 0x0F;
    v[1] = ++target;
    benchmark::DoNotOptimize(co::encode_pdo(0x201, map, v, false, f));
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_CanEncodeRpdo);

void BM_CanDecodeTpdo(benchmark::State& state) {
  co::PdoMapping map;
  (void)map.add(0x6041, 0, 16);
  (void)map.add(0x6064, 0, 32);
  cb::Frame f;
  f.id = 0x181;
  f.len = 6;
  f.data = {0x37, 0x02, 0x10, 0x27, 0, 0};
  co::PdoValues v{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(co::decode_pdo(f, 0x181, map, v));
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(BM_CanDecodeTpdo);

void BM_CanSdoRoundTrip(benchmark::State& state) {
  cb::Frame f;
  co::SdoMessage m;
  for (auto _ : state) {
    benchmark::DoNotOptimize(co::encode_sdo_request(co::sdo_write(1, 0x607A, 0, 4, 1234), f));
    benchmark::DoNotOptimize(co::decode_sdo_request(f, m));
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_CanSdoRoundTrip);

void BM_Cia402MasterUpdate(benchmark::State& state) {
  cb::cia402::DriveStateMachine sm(std::chrono::seconds(5));
  sm.request(cb::cia402::Target::enabled, std::chrono::nanoseconds(0));
  std::int64_t t = 0;
  for (auto _ : state) {
    t += 1'000'000;
    benchmark::DoNotOptimize(sm.update(0x0237, std::chrono::nanoseconds(t)));
  }
}
BENCHMARK(BM_Cia402MasterUpdate);

void BM_CanUnitsToCounts(benchmark::State& state) {
  cb::JointScale s{1048576.0 * 160.0 / 6.283185307179586, 1, 0};
  double q = 0.1;
  std::int32_t c = 0;
  for (auto _ : state) {
    q += 1e-6;
    benchmark::DoNotOptimize(cb::position_to_counts(s, q, c));
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_CanUnitsToCounts);

// Six drives through one full 1 kHz-style cycle each: SYNC in, RPDO in, TPDOs out.
void BM_DriveEmulatorSixNodeCycle(benchmark::State& state) {
  std::vector<std::unique_ptr<cb::DriveEmulator>> drives;
  for (int n = 1; n <= 6; ++n) {
    cb::DriveEmulatorConfig c;
    c.node = static_cast<co::NodeId>(n);
    c.rpdo_count = 1;
    c.rpdo[0].mapping = rpdo_map();
    c.tpdo_count = 1;
    (void)c.tpdo[0].mapping.add(0x6041, 0, 16);
    (void)c.tpdo[0].mapping.add(0x6064, 0, 32);
    drives.push_back(std::make_unique<cb::DriveEmulator>(c));
  }
  cb::Frame start;
  (void)co::encode_nmt(co::NmtCommand::start, 0, start);
  cb::Frame sync;
  (void)co::encode_sync(0, sync);
  std::array<cb::Frame, 16> out;
  for (auto& d : drives) {
    d->on_frame(start, std::chrono::nanoseconds(0));
  }
  std::int64_t t = 0;
  const co::PdoMapping map = rpdo_map();
  for (auto _ : state) {
    t += 1'000'000;
    for (auto& d : drives) {
      d->on_frame(sync, std::chrono::nanoseconds(t));
      cb::Frame rpdo;
      co::PdoValues v{};
      v[0] = 0x0F;
      (void)co::encode_pdo(co::cob_rpdo(1, d->node()), map, v, false, rpdo);
      d->on_frame(rpdo, std::chrono::nanoseconds(t));
      benchmark::DoNotOptimize(d->poll(std::chrono::nanoseconds(t), out));
    }
  }
}
BENCHMARK(BM_DriveEmulatorSixNodeCycle);

}  // namespace
