#pragma once
/// The backend as `serve` hands it to each Controller it starts: one backend configured once
/// for the whole serve run, activated at each enable and deactivated at each disable (a
/// Controller calls hw.configure() every time it is built; the simulator's configure would build
/// a fresh world, the CAN bring-up would run again). Everything else is forwarded. read() also
/// publishes the backend's ground truth of the object (the simulator's cylinder) for other
/// threads, which hal::HardwareInterface::object_pose() alone cannot serve (control thread only).
///
/// One controller per backend: from activate() to the end of deactivate() one Controller owns
/// the backend, and configure()/activate() of any other are refused (the server answers 409), so
/// an enable racing a disable never runs a second loop beside the one still stopping.
/// emergency_stop() is forwarded (the crash stop of whichever Controller armed this).
///
/// Threads: lifecycle calls on the set-up thread, read/write on the control thread (noexcept, no
/// allocation: state copies of fixed size), object_truth() from one reader thread at a time.

#include "kr210/control/spsc_ring.hpp"
#include "kr210/hal/hardware.hpp"

#include <atomic>

namespace kr210::server {

struct ObjectTruth {
  bool known = false;  ///< the backend has ground truth (the simulator)
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

class SessionBackend final : public hal::HardwareInterface {
 public:
  /// `inner` must outlive this.
  explicit SessionBackend(hal::HardwareInterface& inner) noexcept : inner_(inner) {}

  [[nodiscard]] const char* name() const noexcept override { return inner_.name(); }
  /// The first call configures the backend; later ones only copy its state.
  [[nodiscard]] hal::Status configure() override;
  [[nodiscard]] hal::Status activate() override;
  [[nodiscard]] hal::Status deactivate() override;
  [[nodiscard]] hal::Status shutdown() override;
  [[nodiscard]] hal::ReturnType read(hal::Duration time, hal::Duration period) noexcept override;
  [[nodiscard]] hal::ReturnType write(hal::Duration time, hal::Duration period) noexcept override;
  [[nodiscard]] bool object_pose(Eigen::Isometry3d& pose) const noexcept override {
    return inner_.object_pose(pose);
  }
  /// A backend that clocks the loop (rsi) keeps clocking it through the session.
  [[nodiscard]] hal::Duration paced_period() const noexcept override {
    return inner_.paced_period();
  }
  [[nodiscard]] bool wait_cycle(hal::Duration timeout, std::int64_t& begin_ns) noexcept override {
    return inner_.wait_cycle(timeout, begin_ns);
  }
  bool emergency_stop() noexcept override;
  [[nodiscard]] bool commands_followed_after_error() const noexcept override {
    return inner_.commands_followed_after_error();
  }
  /// A Controller owns the backend (activated, not yet deactivated). Any thread.
  [[nodiscard]] bool owned() const noexcept { return owned_.load(); }

  /// The newest ground truth published by read() (one reader thread at a time).
  [[nodiscard]] ObjectTruth object_truth() noexcept;
  [[nodiscard]] bool configured() const noexcept { return configured_; }
  [[nodiscard]] hal::HardwareInterface& inner() noexcept { return inner_; }

 private:
  void copy_from_inner() noexcept;

  hal::HardwareInterface& inner_;
  bool configured_ = false;
  std::atomic<bool> owned_{false};
  control::TripleBuffer<ObjectTruth> truth_;
  ObjectTruth truth_read_{};
};

}  // namespace kr210::server
