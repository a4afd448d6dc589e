#pragma once
/// kr210::hal, the front door: one interface for the robot's hardware, in the shape of
/// ros2_control's SystemInterface without its strings.
///
/// Lifecycle calls (configure, activate, deactivate, shutdown) run on a non-real-time thread, may
/// allocate and fail with a message. Cycle calls (read, write) run on the control thread only: they
/// are noexcept, never allocate, never block, and return a ReturnType.
///
/// Data exchange goes through the state and command members of this base class: `read` fills
/// state(), the controller fills command() and then calls `write`.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace kr210::hal {

inline constexpr int kNumJoints = 6;
using JointVector = Eigen::Matrix<double, kNumJoints, 1>;
using Duration = std::chrono::nanoseconds;  ///< time since the loop started, and periods

enum class ReturnType : std::uint8_t { ok, error, deactivate };

enum class DriveStatus : std::uint8_t { unknown, disabled, enabled, fault };

struct JointState {
  JointVector position_rad = JointVector::Zero();
  JointVector velocity_rad_s = JointVector::Zero();
  JointVector effort_nm = JointVector::Zero();
  bool effort_valid = false;
  std::array<DriveStatus, kNumJoints> drive{};
  /// Time [loop clock] of the newest feedback in this state; the safety watchdog checks it.
  Duration stamp{0};
};

struct JointCommand {
  JointVector position_rad = JointVector::Zero();
  JointVector velocity_ff_rad_s = JointVector::Zero();
};

enum class GripperAction : std::uint8_t { hold, open, close };

struct GripperCommand {
  GripperAction action = GripperAction::hold;
  double max_force_n = 100.0;  ///< force limit while closing
};

struct GripperState {
  double opening_m = 0.0;  ///< inner gap between the fingers
  double force_n = 0.0;    ///< grip force measured (or estimated)
  bool done = false;       ///< the last open/close has finished (fingers stopped)
  bool holding = false;    ///< fingers stopped on an object (not closed on nothing)
};

/// A collision the backend detected (a simulator's contacts, a drive's collision detection), in
/// the newest feedback. Fixed-size names: filled on the control thread without allocating.
struct CollisionReport {
  bool active = false;          ///< a collision in the last read (cleared by the next read if none)
  std::uint64_t events = 0;     ///< collision onsets since configure (a contact that began)
  std::array<char, 32> part{};  ///< robot part, e.g. "link_3", "finger_left"
  std::array<char, 48> other{};  ///< what it hit: "shelf.board_2", "bin", "floor", "link_1"
  double depth_m = 0.0;          ///< deepest penetration seen in that contact [m]
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  ///< a contact point (base_link)
};

/// Result of a lifecycle call: ok, or a message a user can act on.
struct Status {
  bool ok = true;
  std::string message;
  static Status success() { return {}; }
  static Status failure(std::string why) { return {false, std::move(why)}; }
};

class HardwareInterface {
 public:
  HardwareInterface() = default;
  HardwareInterface(const HardwareInterface&) = delete;
  HardwareInterface& operator=(const HardwareInterface&) = delete;
  HardwareInterface(HardwareInterface&&) = delete;
  HardwareInterface& operator=(HardwareInterface&&) = delete;
  virtual ~HardwareInterface() = default;

  /// Short backend name ("loopback", "sim", "can").
  [[nodiscard]] virtual const char* name() const noexcept = 0;

  // Lifecycle: non-real-time thread.
  [[nodiscard]] virtual Status configure() = 0;
  /// After activate, state() holds the measured position and command() equals it (nothing jumps).
  [[nodiscard]] virtual Status activate() = 0;
  [[nodiscard]] virtual Status deactivate() = 0;
  [[nodiscard]] virtual Status shutdown() = 0;

  // Cycle: control thread only; noexcept, no allocation, no blocking.
  [[nodiscard]] virtual ReturnType read(Duration time, Duration period) noexcept = 0;
  [[nodiscard]] virtual ReturnType write(Duration time, Duration period) noexcept = 0;

  [[nodiscard]] const JointState& state() const noexcept { return state_; }
  [[nodiscard]] const GripperState& gripper_state() const noexcept { return gripper_state_; }
  [[nodiscard]] JointCommand& command() noexcept { return command_; }
  [[nodiscard]] GripperCommand& gripper_command() noexcept { return gripper_command_; }

  /// Ground truth of the manipulated object where the backend knows it (the simulator); false
  /// elsewhere. Control thread.
  [[nodiscard]] virtual bool object_pose(Eigen::Isometry3d& /*pose*/) const noexcept {
    return false;
  }

  /// Collision detection of the backend, updated by read(); inactive where the backend has
  /// none (loopback). Control thread.
  [[nodiscard]] const CollisionReport& collision() const noexcept { return collision_; }

  /// Why the last read/write returned error (names the joint or node); empty when none.
  [[nodiscard]] const char* error_message() const noexcept { return error_.data(); }

 protected:
  /// Records the reason of an error without allocating (truncates past 255 characters).
  template <typename... Args>
  void set_error(const char* format, Args... args) noexcept {
    if constexpr (sizeof...(Args) == 0) {
      std::snprintf(error_.data(), error_.size(), "%s", format);
    } else {
      std::snprintf(error_.data(), error_.size(), format, args...);
    }
  }
  void clear_error() noexcept { error_[0] = '\0'; }

  JointState state_{};
  JointCommand command_{};
  GripperState gripper_state_{};
  GripperCommand gripper_command_{};
  CollisionReport collision_{};

 private:
  std::array<char, 256> error_{};
};

}  // namespace kr210::hal
