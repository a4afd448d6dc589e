#pragma once
// Six emulated CiA 402 drives on the guest's vcan0, served in-process by one thread through a
// SocketCan of their own (the DriveEmulator that kr210-drives wraps), and the bus configuration
// a software-emulated guest can keep. Shared by the Vcan suites of this module.
#include "kr210/can_backend/drive_emulator.hpp"
#include "kr210/can_backend/socketcan.hpp"
#include "kr210/config/can.hpp"
#include "vcan.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace kr210::can_backend::testing_support {

using namespace std::chrono_literals;

/// True once `pred` holds, polling for at most `timeout` (the emulator thread reacts within ~1 ms).
template <typename Pred>
bool eventually(Pred&& pred, std::chrono::milliseconds timeout = 500ms) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) {
      return false;
    }
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

/// config/can.yaml with timeouts a software-emulated guest can keep (see tools/vcan-vm).
inline config::CanConfig test_config() {
  config::CanConfig c = config::load_can_config(config::default_can_config_path());
  c.interface = test::vcan_name();
  c.sdo_timeout_ms = 100;
  c.heartbeat_producer_ms = 50;
  c.heartbeat_consumer_ms = 400;
  c.tpdo_timeout_cycles = 10;
  c.transition_timeout_ms = 1000;
  // The drives' watchdog of the master: generous, as the guest stalls.
  c.master_heartbeat_ms = 50;
  c.drive_heartbeat_consumer_ms = 1000;
  return c;
}

inline std::int32_t initial_counts(int joint) {
  return 100000 * (joint + 1) * (joint % 2 == 0 ? 1 : -1);
}

/// Six emulated drives on the bus, served by one thread through a SocketCan of their own.
class EmulatedDrives {
 public:
  using Tweak = std::function<void(DriveEmulatorConfig&, int joint)>;

  explicit EmulatedDrives(const config::CanConfig& config, Tweak tweak = {},
                          std::uint32_t present_mask = 0x3F) {
    SocketCanOptions o;
    o.interface = config.interface;
    o.fd = true;
    auto opened = SocketCan::open(o);
    if (!opened) {
      throw std::runtime_error(opened.error);
    }
    bus_ = std::make_unique<SocketCan>(std::move(*opened.socket));
    for (int j = 0; j < 6; ++j) {
      if ((present_mask & (1u << j)) == 0) {
        continue;
      }
      DriveEmulatorConfig dc = emulator_config(config, j + 1);
      dc.axis.initial_position_counts = initial_counts(j);
      dc.faults.seed = 100 + static_cast<std::uint64_t>(j);
      if (tweak) {
        tweak(dc, j);
      }
      drives_.push_back(std::make_unique<DriveEmulator>(dc));
      joints_.push_back(j);
    }
    t0_ = std::chrono::steady_clock::now();
    thread_ = std::thread([this] { run(); });
  }
  ~EmulatedDrives() {
    stop_ = true;
    thread_.join();
  }
  EmulatedDrives(const EmulatedDrives&) = delete;
  EmulatedDrives& operator=(const EmulatedDrives&) = delete;

  /// Drive-side faults, by joint bit; take effect within about 1 ms.
  std::atomic<std::uint32_t> mute_tpdo{0};
  std::atomic<std::uint32_t> mute_heartbeat{0};
  std::atomic<std::uint32_t> fault_request{0};

  template <typename F>
  auto with_drive(int joint, F&& f) {
    std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < joints_.size(); ++i) {
      if (joints_[i] == joint) {
        return f(*drives_[i]);
      }
    }
    throw std::logic_error("joint not emulated");
  }

 private:
  void run() {
    std::array<Frame, 32> out{};
    while (!stop_) {
      (void)bus_->wait_readable(1ms);
      std::lock_guard lock(mutex_);
      const auto now = std::chrono::duration_cast<Duration>(std::chrono::steady_clock::now() - t0_);
      Frame f;
      std::chrono::nanoseconds stamp{};
      for (RxResult r = bus_->receive(f, stamp); r != RxResult::none; r = bus_->receive(f, stamp)) {
        if (r == RxResult::frame) {
          for (auto& d : drives_) {
            d->on_frame(f, now);
          }
        }
      }
      const std::uint32_t faults = fault_request.exchange(0);
      for (std::size_t i = 0; i < drives_.size(); ++i) {
        const std::uint32_t bit = 1u << joints_[i];
        if ((faults & bit) != 0) {
          drives_[i]->inject_fault(now);
        }
        const std::size_t n = drives_[i]->poll(now, out);
        for (std::size_t k = 0; k < n; ++k) {
          const std::uint32_t base = out[k].id & 0x780;
          const bool tpdo = base == 0x180 || base == 0x280 || base == 0x380 || base == 0x480;
          if ((tpdo && (mute_tpdo & bit) != 0) || (base == 0x700 && (mute_heartbeat & bit) != 0)) {
            continue;
          }
          (void)bus_->send(out[k]);
        }
      }
    }
  }

  std::unique_ptr<SocketCan> bus_;
  std::vector<std::unique_ptr<DriveEmulator>> drives_;
  std::vector<int> joints_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point t0_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace kr210::can_backend::testing_support
