// libFuzzer target: the drive emulator fed an arbitrary frame sequence (as a master or a broken
// bus would send), with time advancing. Checks it never crashes, never overflows its outbox
// silently beyond its capacity, and every frame it sends is a valid frame.
#include "kr210/can_backend/drive_emulator.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace cb = kr210::can_backend;

namespace {

cb::DriveEmulatorConfig make_config(std::uint8_t selector) {
  cb::DriveEmulatorConfig c;
  c.node = 1;
  c.heartbeat_ms = 10;
  c.rpdo_count = 1;
  c.rpdo[0].number = 1;
  (void)c.rpdo[0].mapping.add(0x6040, 0, 16);
  (void)c.rpdo[0].mapping.add(0x607A, 0, 32);
  c.tpdo_count = 2;
  c.tpdo[0].number = 1;
  (void)c.tpdo[0].mapping.add(0x6041, 0, 16);
  (void)c.tpdo[0].mapping.add(0x6064, 0, 32);
  c.tpdo[1].number = 2;
  c.tpdo[1].transmission_type = static_cast<std::uint8_t>(1 + selector % 3);
  (void)c.tpdo[1].mapping.add(0x606C, 0, 32);
  c.fd = (selector & 0x80) != 0;
  c.faults.drop_probability = (selector & 0x01) ? 0.2 : 0.0;
  c.faults.corrupt_probability = (selector & 0x02) ? 0.2 : 0.0;
  c.faults.delay_cycles = (selector >> 2) & 0x03;
  c.faults.refuse_enable = (selector & 0x10) != 0;
  if (selector & 0x20) {
    c.faults.fault_at = std::chrono::milliseconds(5);
  }
  if (selector & 0x40) {
    c.faults.silence_at = std::chrono::milliseconds(3);
  }
  c.faults.seed = selector;
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) {
    return 0;
  }
  static const std::array<std::uint32_t, 8> kIds{0x000, 0x080, 0x201, 0x601,
                                                 0x301, 0x181, 0x701, 0x602};
  cb::DriveEmulator emu(make_config(data[0]));
  std::array<cb::Frame, 16> out;
  std::chrono::nanoseconds now{0};
  std::size_t i = 1;
  // Each record: [id selector / raw id, len, dt, payload (len bytes, up to 8)].
  while (i + 3 <= size) {
    cb::Frame f;
    const std::uint8_t sel = data[i];
    f.id = (sel & 0x80) ? (static_cast<std::uint32_t>(sel & 0x07) << 8 | data[i + 1])
                        : kIds[sel % kIds.size()];
    f.len = static_cast<std::uint8_t>(data[i + 1] % 9);
    const std::uint8_t dt = data[i + 2];
    i += 3;
    const std::size_t copy = std::min<std::size_t>(f.len, size - i);
    std::memcpy(f.data.data(), data + i, copy);
    i += copy;
    if (f.id == 0x000 && f.len == 2) {
      f.data[1] = f.data[1] & 0x01;  // address node 1 or all, to reach the NMT states often
    }
    emu.on_frame(f, now);
    now += std::chrono::microseconds(static_cast<int>(dt) * 50);
    const std::size_t n = emu.poll(now, out);
    if (n > out.size()) {
      __builtin_trap();
    }
    for (std::size_t k = 0; k < n; ++k) {
      if (out[k].len > 64) {
        __builtin_trap();
      }
    }
  }
  return 0;
}
