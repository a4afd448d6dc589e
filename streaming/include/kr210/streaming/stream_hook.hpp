#pragma once
/// The loop side of the real-time plane: a control::CycleHook that takes the newest streamed
/// target each cycle and makes the arm follow it.
///
/// Per cycle (control thread; noexcept, no allocation, no lock, no system call):
/// 1. Drain the target ring (filled by the receiver thread, UdpPlane) and keep the newest.
/// 2. A Cartesian target is solved by IK (kinematics::InverseKinematics) seeded with the current
///    command, taking the in-limit solution nearest to it (select_nearest). The wrist and
///    shoulder singularities are handled as the IK documents (q4 resp. q1 keep the seed's value).
///    A joint target must lie within the position limits. A target that needs any joint to move
///    more than max_target_jump_rad from the previous target (an IK branch flip, a glitch) is
///    refused and counted (`rejected`); the previous one stays in force.
/// 3. The reference moves on between targets with the velocity estimated from the last two
///    targets (their sender timestamps), for at most extrapolate_max_s; the Tracker follows it
///    jerk-limited within the (speed-scaled) limits, replanned every cycle.
/// 4. No new target for timeout_cycles cycles while streaming: the fault stream_timeout, which
///    the controller latches with its controlled stop from the last command.
///
/// No stale targets: a target received (TargetSample::received_ns) before the controller's
/// activation (CycleContext::active_since_ns: an enable; the hook outlives each Controller it
/// serves), or longer ago than timeout_cycles periods, is dropped and counted (`stale`), never
/// followed.
///
/// Engagement: the first fresh target that arrives while the controller is idle and without
/// fault, and lies within max_target_jump_rad of the controller's last command, starts a stream
/// (from that command, at rest); one further away is refused (`rejected`) and starts nothing. Any
/// stop, fault or other motion of the controller ends it ("released"): a new stream starts only
/// after the peer has paused for timeout_cycles, so a peer that streams on after a stop cannot
/// restart the arm by accident. A target flagged `final` ends the stream without fault once the arm
/// rests on it.

#include "kr210/control/controller.hpp"
#include "kr210/control/spsc_ring.hpp"
#include "kr210/kinematics/kinematics.hpp"
#include "kr210/streaming/datagram.hpp"
#include "kr210/streaming/tracker.hpp"

#include <cstdint>
#include <mutex>

namespace kr210::streaming {

struct StreamConfig {
  int timeout_cycles = 20;           ///< cycles without a new target that end a stream (fault)
  double speed_fraction = 1.0;       ///< (0, 1]: scales the tracking limits (v s, a s^2, j s^3)
  double extrapolate_max_s = 0.012;  ///< how long the reference moves on past the last target
  double max_target_jump_rad = 0.5;  ///< largest joint change between consecutive targets
  int ring_capacity = 64;            ///< targets in flight, receiver -> loop (power of two)
};

/// Throws std::invalid_argument naming the field, the value and the range allowed.
void validate(const StreamConfig& config);

/// A target as the receiver hands it over.
struct TargetSample {
  Target target{};
  std::int64_t received_ns = 0;  ///< CLOCK_MONOTONIC at arrival (older than the enable: dropped)
};

/// What the loop side publishes every cycle.
struct LoopSideState {
  bool valid = false;  ///< false until the first cycle ran
  PlaneMode mode = PlaneMode::waiting;
  std::uint64_t cycle = 0;
  double t_s = 0.0;
  std::uint8_t safety = 0;          ///< control::SafetyState
  std::uint8_t fault = 0;           ///< control::FaultReason
  std::uint32_t last_sequence = 0;  ///< of the last target taken
  std::uint64_t taken = 0;          ///< targets taken by the loop
  std::uint64_t rejected = 0;       ///< unreachable, out of limits or a jump
  std::uint64_t stale = 0;          ///< received before the enable or older than the timeout
  std::uint64_t timeouts = 0;       ///< stream_timeout faults raised
  std::uint64_t streams = 0;        ///< streams started
  int cycles_without_target = 0;
  JointVector q = JointVector::Zero();  ///< measured
  JointVector qd = JointVector::Zero();
  JointVector q_cmd = JointVector::Zero();
  JointVector q_ref = JointVector::Zero();  ///< the reference tracked this cycle
};

class StreamHook final : public control::CycleHook {
 public:
  /// Keeps a copy of the model. Allocates the ring (set-up thread). Throws on a bad config.
  StreamHook(const kinematics::RobotModel& model, const StreamConfig& config);
  StreamHook(const StreamHook&) = delete;
  StreamHook& operator=(const StreamHook&) = delete;
  StreamHook(StreamHook&&) = delete;
  StreamHook& operator=(StreamHook&&) = delete;
  ~StreamHook() override = default;

  /// Producer side (one thread, the receiver): false when the ring is full (count the drop).
  [[nodiscard]] bool offer(const TargetSample& sample) noexcept { return ring_.try_push(sample); }

  /// The newest loop-side state (any thread; readers share a mutex, the loop never waits).
  [[nodiscard]] LoopSideState snapshot() const;

  [[nodiscard]] const StreamConfig& config() const noexcept { return config_; }
  [[nodiscard]] const kinematics::RobotModel& model() const noexcept { return model_; }

  // control::CycleHook (control thread).
  control::HookResult update(const control::CycleContext& ctx, const hal::JointState& measured,
                             control::JointState& setpoint) noexcept override;
  [[nodiscard]] bool drives_motion() const noexcept override { return engaged_; }

 private:
  bool to_joints(const Target& target, JointVector& out) noexcept;
  void take(const TargetSample& sample, double t_s) noexcept;
  void publish(const control::CycleContext& ctx, const hal::JointState& measured) noexcept;

  const kinematics::RobotModel model_;
  const StreamConfig config_;
  const kinematics::InverseKinematics ik_;
  control::SpscRing<TargetSample> ring_;
  mutable control::TripleBuffer<LoopSideState> published_;
  mutable std::mutex reader_mutex_;
  mutable LoopSideState reader_copy_{};

  // Control thread.
  Tracker tracker_;
  kinematics::IkResult ik_result_{};
  bool engaged_ = false;
  bool released_ = false;  ///< ended by the controller: wait for the stream to pause
  bool final_ = false;
  int quiet_cycles_ = 0;  ///< cycles since the last target arrived (engaged or not)
  bool have_previous_ = false;
  JointVector ref_q_ = JointVector::Zero();
  JointVector ref_qd_ = JointVector::Zero();
  double ref_t_s_ = 0.0;  ///< loop time the reference was taken
  std::uint64_t ref_sender_ns_ = 0;
  LoopSideState local_{};
};

}  // namespace kr210::streaming
