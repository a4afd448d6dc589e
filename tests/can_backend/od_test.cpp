// Object dictionary: SDO access checks and abort codes, mapping checks.
#include "kr210/can_backend/od.hpp"

#include <gtest/gtest.h>

#include "alloc_guard.hpp"

using namespace kr210::can_backend;
using od::SdoAbort;

namespace {
od::ObjectDictionary drive() {
  od::DriveObjects o;
  o.node = 3;
  return od::make_drive_dictionary(o);
}
}  // namespace

TEST(ObjectDictionary, ReadsTheDriveObjects) {
  const od::ObjectDictionary d = drive();
  std::uint32_t v = 0;
  std::uint8_t size = 0;
  ASSERT_EQ(d.sdo_read(0x1000, 0, v, size), SdoAbort::none);
  EXPECT_EQ(v, 0x00020192u);
  EXPECT_EQ(size, 4);
  ASSERT_EQ(d.sdo_read(0x1017, 0, v, size), SdoAbort::none);
  EXPECT_EQ(v, 100u);
  EXPECT_EQ(size, 2);
  ASSERT_EQ(d.sdo_read(0x1800, 1, v, size), SdoAbort::none);
  EXPECT_EQ(v, 0x80000183u);  // TPDO1 of node 3, not valid until configured
  ASSERT_EQ(d.sdo_read(0x1401, 1, v, size), SdoAbort::none);
  EXPECT_EQ(v, 0x80000303u);
  ASSERT_EQ(d.sdo_read(0x6060, 0, v, size), SdoAbort::none);
  EXPECT_EQ(v, 8u);
  EXPECT_EQ(size, 1);
  ASSERT_EQ(d.sdo_read(0x6502, 0, v, size), SdoAbort::none);
  EXPECT_EQ(v, 0x80u);
  ASSERT_EQ(d.sdo_read(0x60C2, 2, v, size), SdoAbort::none);
  EXPECT_EQ(v, 0xFDu);  // -3: milliseconds
  for (std::uint16_t index : {0x1001, 0x603F, 0x6040, 0x6041, 0x6061, 0x6064, 0x606C, 0x607A}) {
    EXPECT_EQ(d.sdo_read(index, 0, v, size), SdoAbort::none) << std::hex << index;
  }
}

TEST(ObjectDictionary, AbortCodes) {
  od::ObjectDictionary d = drive();
  std::uint32_t v = 0;
  std::uint8_t size = 0;
  EXPECT_EQ(d.sdo_read(0x2FFF, 0, v, size), SdoAbort::no_object);  // 0x2000.. are vendor objects
  EXPECT_EQ(static_cast<std::uint32_t>(SdoAbort::no_object), 0x06020000u);
  EXPECT_EQ(d.sdo_read(0x6041, 1, v, size), SdoAbort::no_subindex);
  EXPECT_EQ(d.sdo_write(0x6041, 0, 0x0F, 2), SdoAbort::read_only);
  EXPECT_EQ(static_cast<std::uint32_t>(SdoAbort::read_only), 0x06010002u);
  EXPECT_EQ(d.sdo_write(0x1000, 0, 1, 4), SdoAbort::read_only);  // const
  EXPECT_EQ(d.sdo_write(0x6040, 0, 0x0F, 4), SdoAbort::length_mismatch);
  EXPECT_EQ(static_cast<std::uint32_t>(SdoAbort::length_mismatch), 0x06070010u);
  EXPECT_EQ(d.sdo_write(0x1600, 0, 9, 1), SdoAbort::value_range);
  EXPECT_EQ(static_cast<std::uint32_t>(SdoAbort::value_range), 0x06090030u);
  EXPECT_EQ(d.sdo_write(0x6040, 0, 0x0F, 2), SdoAbort::none);
  EXPECT_EQ(d.get(0x6040, 0), 0x0Fu);
  // Signed values: -5 as INT32 fits 0x607A.
  EXPECT_EQ(d.sdo_write(0x607A, 0, static_cast<std::uint32_t>(-5), 4), SdoAbort::none);
  EXPECT_EQ(static_cast<std::int32_t>(d.get(0x607A, 0)), -5);
  // Write only.
  od::ObjectDictionary w;
  w.add(od::Entry{0x2001, 0, 2, od::Access::wo, false, false, 0, 0xFFFF, 0});
  EXPECT_EQ(w.sdo_read(0x2001, 0, v, size), SdoAbort::write_only);
  EXPECT_EQ(static_cast<std::uint32_t>(SdoAbort::write_only), 0x06010001u);
}

TEST(ObjectDictionary, SetUpErrorsThrow) {
  od::ObjectDictionary d;
  d.add(od::Entry{0x2000, 0, 2, od::Access::rw, false, false, 0, 10, 5});
  EXPECT_THROW(d.add(od::Entry{0x2000, 0, 2, od::Access::rw, false, false, 0, 10, 5}),
               std::invalid_argument);
  EXPECT_THROW(d.add(od::Entry{0x2001, 0, 3, od::Access::rw, false, false, 0, 10, 5}),
               std::invalid_argument);
  EXPECT_THROW(d.add(od::Entry{0x2002, 0, 2, od::Access::rw, false, false, 0, 10, 11}),
               std::invalid_argument);
  EXPECT_FALSE(d.set(0x2000, 0, 11));
  EXPECT_TRUE(d.set(0x2000, 0, 10));
}

TEST(ObjectDictionary, MappingChecks) {
  od::ObjectDictionary d = drive();
  ASSERT_EQ(d.sdo_write(0x1A00, 1, od::mapping_value(0x6041, 0, 16), 4), SdoAbort::none);
  ASSERT_EQ(d.sdo_write(0x1A00, 2, od::mapping_value(0x6064, 0, 32), 4), SdoAbort::none);
  EXPECT_EQ(od::check_mapping(d, 0x1A00, 2, true, 64), SdoAbort::none);
  EXPECT_EQ(od::check_mapping(d, 0x1A00, 2, true, 40), SdoAbort::pdo_too_long);
  EXPECT_EQ(od::check_mapping(d, 0x1A00, 2, false, 64), SdoAbort::cannot_map);  // ro in an RPDO
  ASSERT_EQ(d.sdo_write(0x1A00, 3, od::mapping_value(0x6064, 0, 16), 4), SdoAbort::none);
  EXPECT_EQ(od::check_mapping(d, 0x1A00, 3, true, 64), SdoAbort::cannot_map);  // wrong length
  ASSERT_EQ(d.sdo_write(0x1A00, 3, od::mapping_value(0x1017, 0, 16), 4), SdoAbort::none);
  EXPECT_EQ(od::check_mapping(d, 0x1A00, 3, true, 64), SdoAbort::cannot_map);  // not mappable
  ASSERT_EQ(d.sdo_write(0x1A00, 0, 2, 1), SdoAbort::none);
  const canopen::PdoMapping m = od::read_mapping(d, 0x1A00);
  ASSERT_EQ(m.count, 2);
  EXPECT_EQ(m.entries[1].index, 0x6064);
  EXPECT_EQ(m.entries[1].bits, 32);
}

TEST(ObjectDictionary, SdoAccessDoesNotAllocate) {
  od::ObjectDictionary d = drive();
  kr210::testing::AllocGuard guard;
  std::uint32_t sum = 0;
  for (int i = 0; i < 1000; ++i) {
    std::uint32_t v = 0;
    std::uint8_t size = 0;
    (void)d.sdo_write(0x607A, 0, static_cast<std::uint32_t>(i), 4);
    (void)d.sdo_read(0x607A, 0, v, size);
    sum += v;
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(sum, 999u * 1000u / 2u);
}
