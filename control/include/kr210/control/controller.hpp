#pragma once
/// kr210::control::Controller, the front door of the control loop.
///
/// One fixed-rate cycle talks to the hardware only through hal::HardwareInterface, so the same
/// controller drives the loopback machine, the simulator and the CAN drives:
///
///   hw.read -> commands from other threads -> safety check of the state -> motion sample
///   (SequenceRunner, a Trajectory, or the stop) -> cycle hook -> safety check of the command
///   -> hw.write -> statistics, events, telemetry
///
/// No allocation, no blocking lock, no logging I/O inside the cycle. Two clock modes run the very
/// same cycle code:
/// - realtime: start_realtime() spawns the control thread (best-effort mlockall, SCHED_FIFO,
///   affinity, pre-faulted stack, each step logged before the first cycle), which sleeps to
///   absolute CLOCK_MONOTONIC deadlines. Overruns are counted; missed periods are skipped, not
///   caught up; overrun.max_consecutive overruns in a row latch a fault.
/// - stepped: no thread, no sleeping. step() / run_until() run cycles back to back on the
///   caller's thread, the loop clock advancing one period per cycle (deterministic; wake-up
///   latency is 0).
/// - paced (realtime, with a backend whose hal::HardwareInterface::paced_period() is not 0, e.g.
///   RSI's KR C4): the control thread waits for the backend's cycle instead of a deadline, runs
///   the cycle at once and the backend answers within it; config.rate_hz must equal the
///   backend's cycle (configure() throws otherwise). statistics() adds the cycle interval and
///   the receive-to-send time.
///
/// Typical use (the simulator's pick-and-place, either mode):
///
///   Controller controller(robot, controller_config, hardware);
///   controller.configure();                  // hw.configure
///   controller.activate();                   // hw.activate: the first command = measured q
///   MotionSequence seq = ...;                // plan from controller.status().q_cmd
///   if (!seq.plan(robot.model, controller.status().q_cmd, 1.0, period).ok()) ...;
///   controller.submit(seq);                  // copied: the caller may drop `seq` at once
///   // stepped:  controller.run_until([](const ControllerStatus& s) { return s.finished(); });
///   // realtime: controller.start_realtime(); then poll status()/poll_event() until finished
///   controller.shutdown();                   // controlled stop, stop thread, hw.deactivate
///
/// Threads: the constructor, configure, activate, start_realtime, shutdown and the destructor run
/// on one set-up thread. submit, request_stop, acknowledge_fault and command_gripper may be
/// called from one command thread (single producer of the command ring); poll_event from one
/// event thread; status and statistics from any thread. In stepped mode all of these usually run
/// on the caller's one thread, which is fine.
///
/// Collisions: a backend's collision report (hal::HardwareInterface::collision(), e.g. the
/// simulator's contacts) latches the fault `collision` with the part and the obstacle, and makes
/// the same controlled stop as every other command-side fault. acknowledge_fault() clears it once
/// the stop has ended even while the contact lasts: a contact with that obstacle (by any part, at
/// most 5 mm deeper than seen while latched) is then tolerated until it has been gone for 0.25 s,
/// so the arm can be moved out of it (status().contact_tolerated).
///
/// Holding on the brakes: where the backend asks for it (hal::HardwareInterface::hold_after_s(),
/// can.yaml hold_with_brake) or config.hold_after_s does, the controller asks the backend to
/// engage the brakes and disable the drives once the command has stood still that long with no
/// motion queued (no fault latched, no stream). A motion submitted meanwhile is not refused: it
/// waits until the backend has enabled and released again, and starts from the measured, held
/// position. A cycle hook sees MotionMode::holding until then and cannot drive the arm: a jog or
/// a real-time stream does not release the brakes by itself (submit a motion, or hold_with_brake
/// off where jogs or streams are used). While not released the command is the measured position:
/// nothing is ever commanded against a closed brake. configure() refuses holding on a backend that
/// cannot hold.
///
/// Faults (safety.hpp): any violation latches the first fault (reason, cycle, joint, value),
/// starts the jerk-limited stop from the last command (or holds position when the backend itself
/// failed and cannot carry the stop: hal::HardwareInterface::commands_followed_after_error()) and
/// refuses new motion until acknowledge_fault() (effective once the stop has ended; the command is
/// then re-synchronised to the measured position).

#include "kr210/config/controller.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/control/loop.hpp"
#include "kr210/control/motion.hpp"
#include "kr210/control/phase.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/control/safety.hpp"
#include "kr210/control/sequence.hpp"
#include "kr210/control/stats.hpp"
#include "kr210/hal/hardware.hpp"

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace kr210::control {

enum class SafetyState : std::uint8_t { ok = 0, stopping = 1, fault = 2 };

/// What the cycle is executing.
enum class MotionMode : std::uint8_t {
  idle,        ///< holding the last command at rest
  sequence,    ///< a MotionSequence through the SequenceRunner
  trajectory,  ///< a single submitted Trajectory
  stopping,    ///< the jerk-limited stop (request_stop or a fault)
  holding,     ///< a backend fault: the last commanded position, velocity zero (hooks also
               ///< see it while the brakes hold the arm, hold_with_brake)
  /// A cycle hook drives the setpoint (CycleHook::drives_motion(), e.g. the real-time stream of
  /// kr210::streaming). Reported in ControllerStatus only: the cycle itself is idle under it.
  streaming,
};
[[nodiscard]] const char* to_string(MotionMode mode) noexcept;

struct FaultInfo {
  FaultReason reason = FaultReason::none;
  std::uint64_t cycle = 0;
  double t_s = 0.0;
  int joint = -1;  ///< 0-based, -1 when not joint specific
  double value = 0.0;
  double limit = 0.0;
  std::array<char, 192> message{};  ///< human-readable, includes hw.error_message() if any
  /// collision: the robot part and what it hit (hal::CollisionReport), value = depth [m].
  std::array<char, 32> part{};
  std::array<char, 48> obstacle{};
  [[nodiscard]] bool latched() const noexcept { return reason != FaultReason::none; }
};

/// A snapshot of the controller, published every cycle.
struct ControllerStatus {
  std::uint64_t cycle = 0;  ///< cycles run so far
  double t_s = 0.0;         ///< loop clock of the last cycle
  Phase phase = Phase::idle;
  SafetyState safety = SafetyState::ok;
  MotionMode motion = MotionMode::idle;
  RunnerStatus runner = RunnerStatus::idle;
  RunnerFailure runner_failure = RunnerFailure::none;
  int step = 0;                        ///< current step of the running sequence
  std::uint64_t motion_id = 0;         ///< id of the motion running or last run (submit's result)
  std::uint64_t last_finished_id = 0;  ///< highest motion id that ended (done, failed, stopped)
  JointVector q_cmd = JointVector::Zero();  ///< last command written (plan new motions from it)
  JointVector qd_cmd = JointVector::Zero();
  JointVector q = JointVector::Zero();  ///< last measured position
  hal::GripperState gripper{};
  FaultInfo fault{};  ///< reason none unless a fault is latched
  bool configured = false;
  bool active = false;
  /// Holding on the brakes (hold_with_brake): anything but released means the drives are, or
  /// are going, disabled on closed brakes and a submitted motion waits for the release.
  hal::HoldState hold = hal::HoldState::released;
  /// An acknowledged collision's contact lasts and is tolerated (the same pair, no deeper): the
  /// arm may be moved out of it. Any other contact, or a deeper one, latches `collision` again.
  bool contact_tolerated = false;

  /// No motion running or stopping (idle or holding). A motion submitted but not yet taken by
  /// the control thread does not count: compare motion_id / last_finished_id with submit's id.
  [[nodiscard]] bool at_rest() const noexcept {
    return motion == MotionMode::idle || motion == MotionMode::holding;
  }
};

enum class EventKind : std::uint8_t {
  motion_accepted,  ///< a submitted sequence/trajectory started (motion_id)
  motion_rejected,  ///< refused: fault latched, busy, or not starting at the command (message)
  phase_changed,    ///< phase -> new phase; previous_phase lasted duration_s
  step_finished,    ///< step `step` of the sequence ended
  sequence_done,    ///< the motion `motion_id` completed
  sequence_failed,  ///< the runner failed (failure)
  stop_requested,   ///< request_stop() took effect: the stop trajectory started
  stopped,          ///< the stop ended: at rest
  fault_latched,    ///< fault (reason, joint, value, limit, message)
  fault_acknowledged,
  brakes_engaging,   ///< standstill for hold_after_s: the backend engages brakes, then disables
  brakes_held,       ///< brakes closed, drives disabled
  brakes_releasing,  ///< a motion waits: the backend enables, then releases the brakes
  brakes_released,   ///< enabled on open brakes again; the waiting motion starts now
};
[[nodiscard]] const char* to_string(EventKind kind) noexcept;

struct Event {
  EventKind kind = EventKind::phase_changed;
  std::uint64_t cycle = 0;
  double t_s = 0.0;
  Phase phase = Phase::idle;           ///< the phase now
  Phase previous_phase = Phase::idle;  ///< phase_changed: the phase that ended
  double duration_s = 0.0;             ///< phase_changed: how long previous_phase lasted
  int step = -1;
  std::uint64_t motion_id = 0;
  FaultReason fault = FaultReason::none;
  RunnerFailure failure = RunnerFailure::none;
  std::array<char, 192> message{};
};
/// One line describing an event (allocates: not for the control thread).
[[nodiscard]] std::string describe(const Event& event);

/// Submission result: the id of the queued motion, or 0 and why not.
struct SubmitResult {
  std::uint64_t id = 0;
  const char* error = nullptr;  ///< static text when refused before queueing
  [[nodiscard]] bool ok() const noexcept { return id != 0; }
};

/// What a cycle hook sees of the controller at its point in the cycle (control thread).
struct CycleContext {
  double t_s = 0.0;                      ///< loop time of this cycle
  std::uint64_t cycle = 0;               ///< index of this cycle
  double period_s = 0.0;                 ///< the loop period
  MotionMode motion = MotionMode::idle;  ///< what the controller runs (never `streaming` here)
  SafetyState safety = SafetyState::ok;
  FaultReason fault = FaultReason::none;     ///< the latched fault, if any
  const JointState* last_command = nullptr;  ///< the command written in the previous cycle
  std::int64_t now_ns = 0;           ///< CLOCK_MONOTONIC at the start of this cycle (0: not known)
  std::int64_t active_since_ns = 0;  ///< CLOCK_MONOTONIC when activate() had activated the backend
};

/// A hook's verdict on its cycle: a fault (reason != none) is latched like a failed command
/// check, with the same controlled stop from the last command.
struct HookResult {
  Violation fault{};
  const char* message = nullptr;  ///< static text for the fault message, or nullptr
};

/// Optional per-cycle extension (a workload, an online filter, a streamed setpoint). Runs on the
/// control thread after the motion sample and before the command checks, so anything it does to
/// `setpoint` is checked. Must be noexcept and allocation free.
///
/// A hook overrides either the simple on_cycle() or update(), which also sees the controller's
/// state and may latch a fault. A hook that drives the arm by itself (streaming) answers
/// drives_motion() = true while it does: the controller then refuses submitted motions ("busy"),
/// reports MotionMode::streaming, and request_stop()/shutdown() brake from the hook's last
/// command; the hook must then leave the setpoint alone while ctx.motion is not idle.
class CycleHook {
 public:
  virtual ~CycleHook() = default;
  virtual void on_cycle(double /*t_s*/, const hal::JointState& /*measured*/,
                        JointState& /*setpoint*/) noexcept {}
  /// Called just before on_cycle with the cycle's motion mode and safety state (default: ignored).
  /// A hook that drives the arm by itself (a jog, streamed targets) acts only while the motion is
  /// idle and safety ok, and leaves the setpoint alone during the stop or hold a fault starts.
  virtual void on_cycle_state(MotionMode /*motion*/, SafetyState /*safety*/) noexcept {}
  /// The controller calls this one; the default runs on_cycle_state and on_cycle.
  virtual HookResult update(const CycleContext& ctx, const hal::JointState& measured,
                            JointState& setpoint) noexcept {
    on_cycle_state(ctx.motion, ctx.safety);
    on_cycle(ctx.t_s, measured, setpoint);
    return {};
  }
  /// Read by the control thread only, between cycles.
  [[nodiscard]] virtual bool drives_motion() const noexcept { return false; }
};

/// A lifecycle call of the backend failed (configure, activate, deactivate): the hardware, not
/// the input, is at fault, so a command reports it with exit status 1, not the usage code 2.
class HardwareError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What the control thread got from the real-time set-up, read back from the thread itself
/// (pthread_getschedparam) after apply_realtime_setup.
struct RealtimeGranted {
  bool known = false;         ///< false until start_realtime() has returned
  int policy = 0;             ///< SCHED_OTHER (0), SCHED_FIFO, ... as granted
  int priority = 0;           ///< the granted sched_priority (0 under SCHED_OTHER)
  std::vector<RtStep> steps;  ///< each set-up step, granted or refused with why
};

class Controller {
 public:
  /// Keeps references to all three: they must outlive the controller. Allocates the rings.
  Controller(const config::RobotConfig& robot, const config::ControllerConfig& config,
             hal::HardwareInterface& hardware);
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;
  Controller(Controller&&) = delete;
  Controller& operator=(Controller&&) = delete;
  /// shutdown() if still active (errors are swallowed here: call shutdown() to see them).
  ~Controller();

  // ---- Lifecycle (set-up thread; throw std::runtime_error with the backend's message) ----
  /// hw.configure; throws std::invalid_argument when holding on the brakes is asked for and the
  /// backend cannot hold (hal::HardwareInterface::supports_hold()).
  void configure();
  /// hw.activate; the first command is the measured position. Opens the telemetry file
  /// (config.telemetry) and starts its writer thread. After this, either start_realtime() or
  /// step() — not both.
  void activate();
  /// Spawns the control thread; returns once the RT set-up is logged and the loop is running.
  void start_realtime();
  /// Controlled stop (waits until at rest, at most `timeout_s` of loop time), stops the control
  /// thread, hw.deactivate, writes the remaining telemetry and closes the file. Idempotent.
  void shutdown(double timeout_s = 30.0);

  // ---- Stepped clock (caller's thread; never with start_realtime) ----
  /// Runs one cycle at loop time cycle * period. Returns false if not active.
  bool step();
  /// Runs cycles until `done(status())` is true or `max_cycles` ran; returns the cycles run.
  template <typename Predicate>
  std::uint64_t run_until(Predicate&& done, std::uint64_t max_cycles = UINT64_MAX) {
    std::uint64_t n = 0;
    while (n < max_cycles && !done(status())) {
      if (!step()) {
        break;
      }
      ++n;
    }
    return n;
  }

  // ---- Commands (command thread; through the lock-free command ring) ----
  /// Copies a planned sequence (it must start at status().q_cmd); the copy is owned here and
  /// freed once the control thread is done with it. Refused (id 0) if not planned, the ring is
  /// full, or not active; refused later (event motion_rejected) if a fault is latched or a motion
  /// is running.
  SubmitResult submit(const MotionSequence& sequence);
  /// The same for one trajectory (started at its time 0), recorded with `phase`.
  SubmitResult submit(const Trajectory& trajectory, Phase phase = Phase::user_motion);
  /// Jerk-limited stop of the running motion (no-op at rest). False if the ring is full.
  bool request_stop();
  /// Clears the latched fault once the stop has ended. False if the ring is full.
  bool acknowledge_fault();
  /// Gripper action while no sequence runs (a sequence drives the gripper itself).
  bool command_gripper(const hal::GripperCommand& command);

  /// Before start_realtime()/the first step() only. The hook must outlive the controller.
  void set_cycle_hook(CycleHook* hook) noexcept;

  // ---- Observation ----
  /// The next event, if any (event thread).
  bool poll_event(Event& out);
  /// The newest published status (any thread).
  [[nodiscard]] ControllerStatus status() const;
  [[nodiscard]] FaultInfo last_fault() const { return status().fault; }
  /// Statistics so far (any thread, also while running).
  [[nodiscard]] StatsReport statistics() const;
  /// Rows the telemetry writer has written (header excluded).
  [[nodiscard]] std::uint64_t telemetry_rows_written() const noexcept;
  /// Why writing the telemetry file failed (path and errno text), empty if it did not or there
  /// is no file. Complete after shutdown(); a run whose telemetry failed has lost data.
  [[nodiscard]] std::string telemetry_error() const;
  /// The real-time set-up the control thread was granted (realtime clock, after
  /// start_realtime()); `known` false otherwise.
  [[nodiscard]] RealtimeGranted realtime_granted() const;
  [[nodiscard]] ClockMode clock_mode() const noexcept;
  [[nodiscard]] double period_s() const noexcept;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace kr210::control
