#include "kr210/control/controller.hpp"

#include "kr210/control/fail_safe.hpp"
#include "kr210/control/rt_setup.hpp"
#include "kr210/control/spsc_ring.hpp"
#include "kr210/control/telemetry.hpp"
#include "standstill_hold.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <future>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <pthread.h>
#include <sched.h>

namespace kr210::control {

const char* to_string(MotionMode mode) noexcept {
  switch (mode) {
    case MotionMode::idle:
      return "idle";
    case MotionMode::sequence:
      return "sequence";
    case MotionMode::trajectory:
      return "trajectory";
    case MotionMode::stopping:
      return "stopping";
    case MotionMode::holding:
      return "holding";
    case MotionMode::streaming:
      return "streaming";
  }
  return "unknown";
}

const char* to_string(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::motion_accepted:
      return "motion_accepted";
    case EventKind::motion_rejected:
      return "motion_rejected";
    case EventKind::phase_changed:
      return "phase_changed";
    case EventKind::step_finished:
      return "step_finished";
    case EventKind::sequence_done:
      return "sequence_done";
    case EventKind::sequence_failed:
      return "sequence_failed";
    case EventKind::stop_requested:
      return "stop_requested";
    case EventKind::stopped:
      return "stopped";
    case EventKind::fault_latched:
      return "fault_latched";
    case EventKind::fault_acknowledged:
      return "fault_acknowledged";
    case EventKind::brakes_engaging:
      return "brakes_engaging";
    case EventKind::brakes_held:
      return "brakes_held";
    case EventKind::brakes_releasing:
      return "brakes_releasing";
    case EventKind::brakes_released:
      return "brakes_released";
  }
  return "unknown";
}

std::string describe(const Event& e) {
  char line[512];
  switch (e.kind) {
    case EventKind::phase_changed:
      std::snprintf(line, sizeof line, "t=%.3f cycle %llu: phase %s -> %s (%s lasted %.3f s)",
                    e.t_s, static_cast<unsigned long long>(e.cycle), phase_name(e.previous_phase),
                    phase_name(e.phase), phase_name(e.previous_phase), e.duration_s);
      break;
    case EventKind::fault_latched:
      std::snprintf(line, sizeof line, "t=%.3f cycle %llu: fault %s: %s", e.t_s,
                    static_cast<unsigned long long>(e.cycle), to_string(e.fault), e.message.data());
      break;
    case EventKind::sequence_failed:
      std::snprintf(line, sizeof line, "t=%.3f cycle %llu: motion %llu failed at step %d (%s): %s",
                    e.t_s, static_cast<unsigned long long>(e.cycle),
                    static_cast<unsigned long long>(e.motion_id), e.step, phase_name(e.phase),
                    to_string(e.failure));
      break;
    default:
      std::snprintf(line, sizeof line, "t=%.3f cycle %llu: %s motion %llu step %d phase %s %s",
                    e.t_s, static_cast<unsigned long long>(e.cycle), to_string(e.kind),
                    static_cast<unsigned long long>(e.motion_id), e.step, phase_name(e.phase),
                    e.message.data());
      break;
  }
  return line;
}

namespace detail {

enum class CommandKind : std::uint8_t { sequence, trajectory, stop, acknowledge, gripper };

/// What crosses the command ring. Motion objects are passed by pointer: they are owned by the
/// Controller's non-real-time side (Impl::owned_) and freed only after the control thread has
/// published that it no longer uses them (consumed_id_ / in_use_id_).
struct Command {
  CommandKind kind = CommandKind::stop;
  std::uint64_t id = 0;
  const MotionSequence* sequence = nullptr;
  const Trajectory* trajectory = nullptr;
  Phase phase = Phase::user_motion;
  hal::GripperCommand gripper{};
};

}  // namespace detail

namespace {

using detail::Command;
using detail::CommandKind;

constexpr std::size_t kCommandRing = 64;
constexpr std::size_t kEventRing = 1024;

template <std::size_t N>
void copy_text(std::array<char, N>& out, const char* text) noexcept {
  std::snprintf(out.data(), N, "%s", text == nullptr ? "" : text);
}

std::size_t round_up_pow2(std::int64_t value) {
  std::size_t n = 2;
  while (n < static_cast<std::size_t>(std::max<std::int64_t>(value, 2))) {
    n <<= 1;
  }
  return n;
}

}  // namespace

class Controller::Impl {
 public:
  Impl(const config::RobotConfig& robot, const config::ControllerConfig& config,
       hal::HardwareInterface& hw)
      : robot_(robot),
        config_(config),
        hw_(hw),
        period_ns_(config.period_ns()),
        safety_(robot.model.limits, config.safety, config.period_s()),
        commands_(kCommandRing),
        events_(kEventRing),
        // Without telemetry the ring is never pushed to: do not allocate its records.
        telemetry_ring_(config.telemetry.enabled ? round_up_pow2(config.telemetry.ring_capacity)
                                                 : 2) {}

  ~Impl() {
    try {
      shutdown(5.0);
    } catch (const std::exception& e) {
      spdlog::error("controller: shutdown in destructor failed: {}", e.what());
    }
  }

  // ---------------------------------------------------------------- lifecycle (set-up thread)
  void configure() {
    const hal::Status status = hw_.configure();
    if (!status.ok) {
      throw HardwareError(std::string("configure ") + hw_.name() + ": " + status.message);
    }
    const double hold_after_s =
        config_.hold_after_s > 0.0 ? config_.hold_after_s : hw_.hold_after_s();
    if (hold_after_s > 0.0 && !hw_.supports_hold()) {
      throw std::invalid_argument(
          std::string("configure ") + hw_.name() +
          ": holding on the brakes after standing still (hold_with_brake, hold_after_s " +
          std::to_string(hold_after_s) + " s) is asked for, but the " + hw_.name() +
          " backend cannot engage brakes and disable its drives; turn hold_with_brake off or "
          "use a backend with brakes (can, with `brake:` on the joints)");
    }
    if (const auto paced = hw_.paced_period().count(); paced != 0 && paced != period_ns_) {
      throw std::invalid_argument(
          std::string("configure ") + hw_.name() + ": the backend clocks the loop every " +
          std::to_string(static_cast<double>(paced) * 1e-6) + " ms, the controller runs at " +
          std::to_string(config_.rate_hz) + " Hz; set rate_hz to " +
          std::to_string(1e9 / static_cast<double>(paced)) + " (the backend's cycle)");
    }
    standstill_.configure(hold_after_s);
    configured_ = true;
    publish_status();
  }

  void activate() {
    if (!configured_) {
      throw std::runtime_error("activate: configure() the controller first");
    }
    if (hw_.cycle_halted()) {
      throw HardwareError(std::string("activate ") + hw_.name() +
                          ": the backend was halted by the crash stop (emergency_stop)");
    }
    // The crash stop (fail_safe.hpp) for every user of the library: where the program left the
    // crash signals at their default action, a crash now stops this backend's drives.
    install_crash_handlers(false);
    const hal::Status status = hw_.activate();
    if (!status.ok) {
      throw HardwareError(std::string("activate ") + hw_.name() + ": " + status.message);
    }
    armed_ = arm_crash_stop(hw_);
    active_since_ns_ = monotonic_now_ns();
    const JointVector q0 = hw_.command().position_rad;
    if (!q0.allFinite()) {
      throw std::runtime_error(std::string("activate ") + hw_.name() +
                               ": the measured position is not finite");
    }
    last_ = JointState{};
    last_.q = q0;
    hold_ = last_;
    measured_q_ = hw_.state().position_rad;
    gripper_cmd_ = hw_.gripper_command();
    standstill_.reset();
    still_q_ = q0;
    waiting_ = false;
    hold_seen_ = hal::HoldState::released;
    if (config_.telemetry.enabled) {
      writer_ = std::make_unique<TelemetryWriter>(config_.telemetry.path, telemetry_ring_);
    }
    active_ = true;
    publish_status();
  }

  void start_realtime() {
    if (!active_) {
      throw std::runtime_error("start_realtime: activate() the controller first");
    }
    if (mode_set_) {
      throw std::runtime_error("start_realtime: the loop is already running (or stepped)");
    }
    mode_set_ = true;
    mode_ = ClockMode::realtime;
    auto report = rt_ready_.get_future();
    running_.store(true);
    thread_ = std::thread([this] { thread_main(); });
    log_report(report.get());
    go_.store(true, std::memory_order_release);
    spdlog::info("controller: realtime loop running at {:.1f} Hz on {}", config_.rate_hz,
                 hw_.name());
  }

  void shutdown(double timeout_s) {
    if (!active_) {
      return;
    }
    // Controlled stop first, while the loop still runs.
    (void)push_command({CommandKind::stop});
    const auto wait_cycles = static_cast<std::uint64_t>(timeout_s / config_.period_s());
    if (mode_ == ClockMode::realtime && running_.load()) {
      const auto until =
          std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
      // Wait for the stop to be seen (motion mode no longer sequence/trajectory) and finished.
      const std::uint64_t start_cycle = status().cycle;
      while (std::chrono::steady_clock::now() < until) {
        const ControllerStatus s = status();
        if (s.cycle > start_cycle + 1 && s.at_rest() && commands_.empty()) {
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      running_.store(false);
      if (thread_.joinable()) {
        thread_.join();
      }
    } else {
      std::uint64_t n = 0;
      step();
      while (n++ < wait_cycles && !(status_local_.at_rest() && commands_.empty())) {
        step();
      }
    }
    const hal::Status status = hw_.deactivate();
    if (armed_) {
      disarm_crash_stop(hw_);
      armed_ = false;
    }
    active_ = false;
    publish_status();
    if (writer_) {
      writer_->finish();
    }
    owned_.clear();
    if (!status.ok) {
      throw HardwareError(std::string("deactivate ") + hw_.name() + ": " + status.message);
    }
  }

  // ----------------------------------------------------------------------- stepped clock
  bool step() {
    if (!active_ || mode_ == ClockMode::realtime) {
      return false;
    }
    mode_set_ = true;
    const std::int64_t time_ns = static_cast<std::int64_t>(cycle_) * period_ns_;
    run_cycle(time_ns, period_ns_, 0, 0);
    return true;
  }

  // ---------------------------------------------------------------- commands (command thread)
  SubmitResult submit_sequence(const MotionSequence& sequence) {
    if (!active_) {
      return {0, "controller not active"};
    }
    if (!sequence.planned()) {
      return {0, "sequence not planned (MotionSequence::plan failed or was not called)"};
    }
    collect_garbage();
    Owned owned;
    owned.id = ++next_id_;
    owned.sequence = std::make_unique<MotionSequence>(sequence);
    Command command{CommandKind::sequence, owned.id, owned.sequence.get()};
    owned_.push_back(std::move(owned));
    if (!push_command(command)) {
      owned_.pop_back();
      return {0, "command ring full"};
    }
    return {command.id, nullptr};
  }

  SubmitResult submit_trajectory(const Trajectory& trajectory, Phase phase) {
    if (!active_) {
      return {0, "controller not active"};
    }
    collect_garbage();
    Owned owned;
    owned.id = ++next_id_;
    owned.trajectory = std::make_unique<Trajectory>(trajectory);
    Command command{CommandKind::trajectory, owned.id, nullptr, owned.trajectory.get(), phase};
    owned_.push_back(std::move(owned));
    if (!push_command(command)) {
      owned_.pop_back();
      return {0, "command ring full"};
    }
    return {command.id, nullptr};
  }

  bool push_command(const Command& command) noexcept { return commands_.try_push(command); }

  bool poll_event(Event& out) { return events_.try_pop(out); }

  ControllerStatus status() const {
    std::lock_guard<std::mutex> lock(status_mutex_);  // readers only; the writer never waits
    status_buffer_.read(status_reader_copy_);
    return status_reader_copy_;
  }

  StatsReport statistics() const {
    StatsReport r;
    r.cycles = stats_.cycles.load();
    r.overruns = stats_.overruns.load();
    r.skipped_periods = stats_.skipped_periods.load();
    r.max_consecutive_overruns = stats_.max_consecutive_overruns.load();
    r.telemetry_dropped = telemetry_dropped_.load();
    r.events_dropped = events_dropped_.load();
    r.period_us = static_cast<double>(period_ns_) * 1e-3;
    const auto first = stats_.first_wake_ns.load();
    const auto last = stats_.last_wake_ns.load();
    const auto periods = r.cycles + r.skipped_periods;
    if (mode_ == ClockMode::realtime && periods > 1) {
      r.mean_period_us =
          static_cast<double>(last - first) * 1e-3 / static_cast<double>(periods - 1);
    } else {
      r.mean_period_us = r.period_us;
    }
    r.wakeup = summarize(stats_.wakeup);
    r.compute = summarize(stats_.compute);
    r.paced = hw_.paced_period().count() != 0 && mode_ == ClockMode::realtime;
    r.interval = summarize(stats_.interval);
    r.receive_to_send = summarize(stats_.receive_to_send);
    r.histogram_bin_us = config_.stats.histogram_bin_us;
    r.wakeup_histogram = linear_histogram(stats_.wakeup, config_.stats.histogram_bin_us,
                                          config_.stats.histogram_max_us);
    r.compute_histogram = linear_histogram(stats_.compute, config_.stats.histogram_bin_us,
                                           config_.stats.histogram_max_us);
    return r;
  }

  std::uint64_t telemetry_rows() const noexcept { return writer_ ? writer_->rows_written() : 0; }
  std::string telemetry_error() const { return writer_ ? writer_->error() : std::string(); }
  RealtimeGranted realtime_granted() const { return granted_; }

  void set_hook(CycleHook* hook) noexcept { hook_ = hook; }
  ClockMode mode() const noexcept { return mode_; }
  double period_s() const noexcept { return config_.period_s(); }

 private:
  struct Owned {
    std::uint64_t id = 0;
    std::unique_ptr<MotionSequence> sequence;
    std::unique_ptr<Trajectory> trajectory;
  };

  // Frees the submitted motions the control thread has consumed and no longer uses.
  void collect_garbage() {
    const auto consumed = consumed_id_.load(std::memory_order_acquire);
    const auto in_use = in_use_id_.load(std::memory_order_acquire);
    std::erase_if(owned_, [&](const Owned& o) { return o.id <= consumed && o.id != in_use; });
  }

  void thread_main() {
    install_signal_stack();  // the crash stop runs even when this thread overflows its stack
    RtReport report = apply_realtime_setup(config_.realtime);
    // Read back what the thread got, whatever the report says was asked (published to the
    // set-up thread by the promise below).
    sched_param param{};
    int policy = SCHED_OTHER;
    if (pthread_getschedparam(pthread_self(), &policy, &param) == 0) {
      granted_.policy = policy;
      granted_.priority = param.sched_priority;
    }
    granted_.known = true;
    granted_.steps = report.steps;
    rt_ready_.set_value(std::move(report));
    while (!go_.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    if (hw_.paced_period().count() != 0) {
      paced_main();
      return;
    }
    const std::int64_t origin = monotonic_now_ns() + period_ns_;
    std::int64_t deadline = origin;
    std::int64_t previous_time = -period_ns_;
    while (running_.load(std::memory_order_relaxed)) {
      sleep_until_ns(deadline);
      const std::int64_t wake = monotonic_now_ns();
      const std::int64_t time_ns = deadline - origin;
      run_cycle(time_ns, time_ns - previous_time, wake, deadline + period_ns_);
      previous_time = time_ns;
      const NextDeadline next = next_deadline(deadline, period_ns_, monotonic_now_ns());
      if (next.skipped > 0) {
        stats_.skipped_periods.fetch_add(static_cast<std::uint64_t>(next.skipped),
                                         std::memory_order_relaxed);
      }
      deadline = next.deadline_ns;
    }
  }

  // The backend is the clock (hal::HardwareInterface::paced_period): wait for its cycle, run
  // one cycle at once, and let its write() answer within it. A wait that times out still runs a
  // cycle, so read() reports the silence and a stop or shutdown goes on.
  void paced_main() {
    const hal::Duration timeout{2 * period_ns_};
    std::int64_t origin = 0;
    std::int64_t previous_time = -period_ns_;
    std::int64_t previous_begin = 0;
    while (running_.load(std::memory_order_relaxed)) {
      std::int64_t begin = 0;
      const bool ready = hw_.wait_cycle(timeout, begin);
      if (!ready || begin == 0) {
        begin = monotonic_now_ns();
      }
      if (origin == 0) {
        origin = begin;
      }
      const std::int64_t time_ns = begin - origin;
      run_cycle(time_ns, time_ns - previous_time, begin, begin + period_ns_);
      previous_time = time_ns;
      if (ready) {
        if (previous_begin != 0) {
          stats_.interval.record(begin - previous_begin);
        }
        stats_.receive_to_send.record(write_end_ns_ - begin);
        previous_begin = begin;
      } else {
        previous_begin = 0;
      }
    }
  }

  // ------------------------------------------------------------------ the cycle (RT thread)
  // wake_ns = 0 in stepped mode; budget_end_ns = the next deadline (0: no deadline).
  void run_cycle(std::int64_t time_ns, std::int64_t dt_ns, std::int64_t wake_ns,
                 std::int64_t budget_end_ns) noexcept {
    const std::int64_t start_ns = wake_ns != 0 ? wake_ns : monotonic_now_ns();
    const std::int64_t latency_ns = wake_ns != 0 ? wake_ns - (budget_end_ns - period_ns_) : 0;
    const hal::Duration time{time_ns};
    const hal::Duration period{dt_ns};
    t_s_ = static_cast<double>(time_ns) * 1e-9;
    // The interpolation clock: one period per cycle that runs. A period the loop missed delays
    // the motion by that period instead of making the command jump ahead, as the clock of a CNC
    // interpolator does; in stepped mode it equals the loop time.
    motion_s_ = static_cast<double>(static_cast<std::int64_t>(cycle_) * period_ns_) * 1e-9;
    const double motion_dt_s = static_cast<double>(period_ns_) * 1e-9;

    // 1. Feedback.
    const hal::ReturnType read = hw_.read(time, period);
    const hal::JointState& state = hw_.state();
    const bool read_ok = read == hal::ReturnType::ok;
    if (read_ok) {
      measured_q_ = state.position_rad;
      const hal::CollisionReport& collision = hw_.collision();
      track_contact(collision);
      if (collision.active && !fault_.latched() && !contact_tolerated(collision)) {
        latch_collision(collision);
      }
    } else {
      latch({FaultReason::backend_read_error, -1, 0.0, 0.0}, hw_.error_message());
    }

    // 2. Commands from other threads.
    Command command;
    while (commands_.try_pop(command)) {
      handle(command);
    }

    // 3. The measured state.
    if (read_ok && !fault_.latched()) {
      const Violation v = safety_.check_state(state, last_.q, time);
      if (!v.ok()) {
        latch(v, nullptr);
      }
    }

    // 4. Brakes, then motion.
    update_hold(read_ok);
    const bool released = hold_seen_ == hal::HoldState::released;
    JointState setpoint = released ? sample_motion(read_ok ? &state : nullptr) : held_setpoint();
    if (hook_ != nullptr) {
      CycleContext ctx;
      ctx.t_s = t_s_;
      ctx.cycle = cycle_;
      ctx.period_s = motion_dt_s;
      // While the brakes hold (or close, or open) a hook must not start driving: it sees the
      // arm held, and its setpoint is replaced by the held one below anyway.
      ctx.motion = released ? motion_ : MotionMode::holding;
      ctx.safety = safety_state();
      ctx.fault = fault_.reason;
      ctx.last_command = &last_;
      ctx.now_ns = start_ns;
      ctx.active_since_ns = active_since_ns_;
      const HookResult verdict = hook_->update(ctx, state, setpoint);
      if (!verdict.fault.ok() && !fault_.latched()) {
        latch(verdict.fault, verdict.message);
        setpoint = sample_motion(nullptr);  // the stop replaces the hook's command
      }
      if (!released) {
        setpoint = held_setpoint();  // never a command against a closed brake, not even a hook's
      }
    }

    // 5. The command.
    if (!fault_.latched()) {
      const Violation v = safety_.check_command(setpoint, last_, cycle_ == 0 ? 0.0 : motion_dt_s);
      if (!v.ok()) {
        latch(v, nullptr);
        setpoint = sample_motion(nullptr);  // the stop (or hold) replaces the bad command
      }
    }

    // 6. Output.
    hal::JointCommand& out = hw_.command();
    out.position_rad = setpoint.q;
    out.velocity_ff_rad_s = setpoint.qd;
    hw_.gripper_command() = gripper_cmd_;
    const hal::ReturnType write = hw_.write(time, period);
    write_end_ns_ = monotonic_now_ns();
    if (write != hal::ReturnType::ok) {
      latch({FaultReason::backend_write_error, -1, 0.0, 0.0}, hw_.error_message());
    }
    const JointState previous = last_;
    last_ = setpoint;
    last_motion_s_ = motion_s_;

    // 7. Accounting.
    const std::int64_t end_ns = monotonic_now_ns();
    const std::int64_t compute_ns = end_ns - start_ns;
    const bool overrun = budget_end_ns != 0 && end_ns > budget_end_ns;
    if (overrun) {
      stats_.overruns.fetch_add(1, std::memory_order_relaxed);
      ++consecutive_overruns_;
      if (consecutive_overruns_ > stats_.max_consecutive_overruns.load(std::memory_order_relaxed)) {
        stats_.max_consecutive_overruns.store(consecutive_overruns_, std::memory_order_relaxed);
      }
      if (consecutive_overruns_ >= static_cast<std::uint64_t>(config_.overrun.max_consecutive) &&
          !fault_.latched()) {
        latch({FaultReason::overrun, -1, static_cast<double>(consecutive_overruns_),
               static_cast<double>(config_.overrun.max_consecutive)},
              nullptr);
      }
    } else {
      consecutive_overruns_ = 0;
    }
    stats_.wakeup.record(latency_ns);
    stats_.compute.record(compute_ns);
    if (cycle_ == 0) {
      stats_.first_wake_ns.store(start_ns, std::memory_order_relaxed);
    }
    stats_.last_wake_ns.store(start_ns, std::memory_order_relaxed);

    const Phase phase = current_phase();
    if (phase != phase_) {
      Event e = make_event(EventKind::phase_changed);
      e.phase = phase;
      e.previous_phase = phase_;
      e.duration_s = t_s_ - phase_start_s_;
      push_event(e);
      phase_ = phase;
      phase_start_s_ = t_s_;
    }

    if (config_.telemetry.enabled) {
      push_telemetry(state, previous, latency_ns, compute_ns, overrun);
    }
    ++cycle_;
    stats_.cycles.store(cycle_, std::memory_order_relaxed);
    publish_status();
  }

  void handle(const Command& c) noexcept {
    switch (c.kind) {
      case CommandKind::sequence:
      case CommandKind::trajectory:
        if (standstill_.enabled() && (waiting_ || standstill_.hold_requested() ||
                                      hw_.hold_state() != hal::HoldState::released)) {
          wait_for_release(c);
        } else {
          start_motion(c);
        }
        break;
      case CommandKind::stop:
        drop_waiting("stopped before the brakes had released");
        if (motion_ == MotionMode::sequence || motion_ == MotionMode::trajectory ||
            hook_streaming()) {
          begin_stop(false);
          push_event(make_event(EventKind::stop_requested));
        }
        break;
      case CommandKind::acknowledge:
        if (fault_.latched()) {
          ack_pending_ = true;
          apply_pending_ack();
        }
        break;
      case CommandKind::gripper:
        if (motion_ != MotionMode::sequence) {
          gripper_cmd_ = c.gripper;
        }
        break;
    }
  }

  void start_motion(const Command& c) noexcept {
    const char* refusal = nullptr;
    const JointVector& start =
        c.sequence != nullptr ? c.sequence->start_q() : c.trajectory->start_state().q;
    if (fault_.latched()) {
      refusal = "fault latched: acknowledge_fault() first";
    } else if (motion_ != MotionMode::idle) {
      refusal = "busy: a motion is running (request_stop() first)";
    } else if (hook_streaming()) {
      refusal =
          "busy: a cycle hook (a jog, the real-time stream) drives the arm (request_stop() first)";
    } else if ((start - last_.q).cwiseAbs().maxCoeff() > config_.safety.following_error_rad) {
      refusal = "does not start at the current command (plan from status().q_cmd)";
    } else if (c.sequence != nullptr && !c.sequence->planned()) {
      refusal = "sequence not planned";
    }
    if (refusal != nullptr) {
      reject_motion(c.id, refusal);
      return;
    }
    in_use_id_.store(c.id, std::memory_order_release);
    consumed_id_.store(c.id, std::memory_order_release);
    motion_id_ = c.id;
    motion_start_s_ = motion_s_;
    if (c.sequence != nullptr) {
      motion_ = MotionMode::sequence;
      runner_.start(*c.sequence, motion_s_);
    } else {
      motion_ = MotionMode::trajectory;
      trajectory_ = c.trajectory;
      trajectory_phase_ = c.phase;
    }
    Event e = make_event(EventKind::motion_accepted);
    e.motion_id = c.id;
    push_event(e);
  }

  // ---- Holding on the brakes (hold_with_brake) ----

  // A motion submitted while the brakes hold (or are closing) waits for the release; one at a
  // time, as a running motion would refuse a second one.
  void wait_for_release(const Command& c) noexcept {
    if (waiting_ || fault_.latched()) {
      reject_motion(c.id, fault_.latched() ? "fault latched: acknowledge_fault() first"
                                           : "busy: a motion is waiting for the brakes to release");
      return;
    }
    waiting_ = true;
    waiting_command_ = c;
  }

  void drop_waiting(const char* why) noexcept {
    if (!waiting_) {
      return;
    }
    waiting_ = false;
    reject_motion(waiting_command_.id, why);
  }

  // The submitter gets its motion object back (consumed) and a motion_rejected event saying why.
  void reject_motion(std::uint64_t id, const char* why) noexcept {
    consumed_id_.store(id, std::memory_order_release);
    Event e = make_event(EventKind::motion_rejected);
    e.motion_id = id;
    copy_text(e.message, why);
    push_event(e);
  }

  // The standstill timer, the requests to the backend, and the waiting motion's start.
  void update_hold(bool read_ok) noexcept {
    if (!standstill_.enabled()) {
      return;
    }
    // Still: nothing runs, and the command (whoever made it, a hook too) did not change.
    const bool unchanged = last_.q == still_q_;
    still_q_ = last_.q;
    const bool still = motion_ == MotionMode::idle && !fault_.latched() && read_ok && unchanged &&
                       last_.qd.isZero() && last_.qdd.isZero();
    const bool streaming =
        hook_ != nullptr && motion_ == MotionMode::idle && hook_->drives_motion();
    const auto request =
        standstill_.update(t_s_, still && !streaming, waiting_ || streaming, hw_.hold_state());
    if (request != detail::StandstillHold::Request::none) {
      if (!hw_.request_hold(request == detail::StandstillHold::Request::hold)) {
        latch({FaultReason::backend_write_error, -1, 0.0, 0.0},
              "the backend refused to hold on or release its brakes");
      }
    }
    const hal::HoldState now = hw_.hold_state();
    if (now != hold_seen_) {
      static constexpr EventKind kEvents[] = {EventKind::brakes_released,
                                              EventKind::brakes_engaging, EventKind::brakes_held,
                                              EventKind::brakes_releasing};
      push_event(make_event(kEvents[static_cast<std::size_t>(now)]));
      if (now == hal::HoldState::released && measured_q_.allFinite()) {
        // Released where the brakes held the arm: the command starts there, nothing jumps.
        last_ = JointState{};
        last_.q = measured_q_;
      }
      hold_seen_ = now;
    }
    if (now == hal::HoldState::released && waiting_ && !standstill_.hold_requested()) {
      waiting_ = false;
      start_motion(waiting_command_);
    }
  }

  // While the brakes are not released the command is the measured position, at rest.
  JointState held_setpoint() const noexcept {
    JointState s;
    s.q = measured_q_.allFinite() ? measured_q_ : last_.q;
    return s;
  }

  // The stop (or the hold) from the last command. The stop trajectory's time 0 is the previous
  // cycle, whose command it starts from.
  void begin_stop(bool hold) noexcept {
    end_motion();
    if (!hold && last_.q.allFinite() && last_.qd.allFinite() && last_.qdd.allFinite()) {
      const PlanStatus planned = plan_stop(robot_.model.limits, last_, stop_);
      if (planned == PlanStatus::ok || planned == PlanStatus::out_of_limits) {
        motion_ = MotionMode::stopping;
        stop_start_s_ = last_motion_s_;
        return;
      }
    }
    motion_ = MotionMode::holding;
    hold_ = JointState{};
    hold_.q = last_.q.allFinite() ? last_.q : measured_q_;
  }

  // Forget the running motion (the control thread no longer touches its object).
  void end_motion() noexcept {
    if (motion_ == MotionMode::sequence || motion_ == MotionMode::trajectory) {
      last_finished_id_ = motion_id_;
      trajectory_ = nullptr;
      in_use_id_.store(0, std::memory_order_release);
    }
  }

  JointState sample_motion(const hal::JointState* state) noexcept {
    JointState setpoint;
    setpoint.q = last_.q;  // hold, velocity and acceleration zero
    switch (motion_) {
      case MotionMode::idle:
      case MotionMode::streaming:  // never the cycle's own mode
        break;
      case MotionMode::holding:
        setpoint = hold_;
        break;
      case MotionMode::stopping: {
        const double t = motion_s_ - stop_start_s_;
        stop_.sample(t, setpoint);
        if (t >= stop_.duration_s()) {
          motion_ = MotionMode::idle;
          rest_phase_ = Phase::idle;
          push_event(make_event(EventKind::stopped));
          apply_pending_ack();
        }
        break;
      }
      case MotionMode::trajectory: {
        const double t = motion_s_ - motion_start_s_;
        trajectory_->sample(t, setpoint);
        if (t >= trajectory_->duration_s()) {
          finish_motion(true);
        }
        break;
      }
      case MotionMode::sequence: {
        const hal::GripperState gripper = hw_.gripper_state();
        const RunnerStatus status = runner_.update(motion_s_, gripper, setpoint, gripper_cmd_);
        if (status == RunnerStatus::step_finished) {
          Event e = make_event(EventKind::step_finished);
          e.step = runner_.current_step() - 1;
          push_event(e);
        } else if (status == RunnerStatus::done) {
          finish_motion(true);
        } else if (status == RunnerStatus::failed) {
          finish_motion(false);
        }
        break;
      }
    }
    (void)state;
    return setpoint;
  }

  void finish_motion(bool done) noexcept {
    Event e = make_event(done ? EventKind::sequence_done : EventKind::sequence_failed);
    e.motion_id = motion_id_;
    if (motion_ == MotionMode::sequence) {
      e.step = runner_.current_step();
      e.failure = runner_.failure();
      // A failure is reported in the phase it happened in (the runner's own is `failed` by
      // now: servers printed "the motion failed in failed").
      e.phase = done ? runner_.current_phase() : phase_;
    }
    push_event(e);
    end_motion();
    motion_ = MotionMode::idle;
    rest_phase_ = done ? Phase::done : Phase::failed;
  }

  void apply_pending_ack() noexcept {
    if (!ack_pending_ || motion_ == MotionMode::stopping) {
      return;
    }
    ack_pending_ = false;
    if (fault_.reason == FaultReason::collision) {
      // The contact may last after the stop (the arm rests against the obstacle): acknowledged,
      // it no longer latches while it stays the same pair and gets no deeper, so the arm can be
      // moved out of it.
      tolerated_.active = true;
      tolerated_.other = fault_.obstacle;
      tolerated_.parts = {};
      tolerated_.parts[0].name = fault_.part;
      tolerated_.parts[0].depth_m = std::max(fault_.value, contact_depth_seen_m_);
      tolerated_.absent_s = 0.0;
    }
    fault_ = FaultInfo{};
    // Restart from where the arm is, as at activation: nothing jumps.
    if (measured_q_.allFinite()) {
      last_ = JointState{};
      last_.q = measured_q_;
    }
    motion_ = MotionMode::idle;
    rest_phase_ = Phase::idle;
    consecutive_overruns_ = 0;
    push_event(make_event(EventKind::fault_acknowledged));
  }

  // The collision detection of the backend: the jerk-limited stop from the last command (the
  // contact may hold the arm back; the stop never drives further than braking needs).
  void latch_collision(const hal::CollisionReport& c) noexcept {
    char message[160];
    std::snprintf(message, sizeof message, "%s hit %s (depth %.1f mm at %.3f, %.3f, %.3f)",
                  c.part.data(), c.other.data(), 1e3 * c.depth_m, c.position_m.x(),
                  c.position_m.y(), c.position_m.z());
    std::snprintf(fault_.part.data(), fault_.part.size(), "%s", c.part.data());
    std::snprintf(fault_.obstacle.data(), fault_.obstacle.size(), "%s", c.other.data());
    latch({FaultReason::collision, -1, c.depth_m, 0.0}, message);
  }

  // The contact an acknowledged collision fault leaves behind (tolerated_): the depth seen while
  // the fault is latched, and the end of the tolerance once the contact has been gone for
  // kContactGoneS of loop time (a contact that flickers while the arm leaves it stays tolerated).
  void track_contact(const hal::CollisionReport& c) noexcept {
    if (fault_.reason == FaultReason::collision && c.active) {
      contact_depth_seen_m_ = std::max(contact_depth_seen_m_, c.depth_m);
    } else if (!fault_.latched()) {
      contact_depth_seen_m_ = 0.0;
    }
    if (!tolerated_.active) {
      return;
    }
    tolerated_.absent_s = c.active ? 0.0 : tolerated_.absent_s + 1e-9 * period_ns_;
    if (tolerated_.absent_s > kContactGoneS) {
      tolerated_.active = false;
    }
  }

  // The acknowledged contact, no deeper than it was (plus kContactMarginM): pushing further
  // into it, or a contact with anything else, latches again. Any robot part may touch that
  // obstacle: the arm rests against it with more than one (both fingers on a board), and a
  // backend reports one pair at a time.
  // "Deeper" is per part: a backend reports one pair at a time, so a part's depth is first known
  // when it is first reported (then its baseline); the latched part's is the deepest seen while
  // latched.
  bool contact_tolerated(const hal::CollisionReport& c) noexcept {
    if (!tolerated_.active || std::strcmp(c.other.data(), tolerated_.other.data()) != 0) {
      return false;
    }
    for (ToleratedContact::Part& p : tolerated_.parts) {
      if (p.name[0] == '\0') {
        p.name = c.part;  // first report of this part
        p.depth_m = c.depth_m;
        return true;
      }
      if (std::strcmp(p.name.data(), c.part.data()) == 0) {
        return c.depth_m <= p.depth_m + kContactMarginM;
      }
    }
    return false;  // more parts than any robot has: not the contact that was acknowledged
  }

  void latch(const Violation& v, const char* backend_message) noexcept {
    if (fault_.latched()) {
      return;  // the first fault is the one that counts
    }
    drop_waiting("fault latched while waiting for the brakes to release");
    fault_.reason = v.reason;
    fault_.cycle = cycle_;
    fault_.t_s = t_s_;
    fault_.joint = v.joint;
    fault_.value = v.value;
    fault_.limit = v.limit;
    if (backend_message != nullptr && backend_message[0] != '\0') {
      std::snprintf(fault_.message.data(), fault_.message.size(), "%s: %s", to_string(v.reason),
                    backend_message);
    } else if (v.joint >= 0) {
      std::snprintf(fault_.message.data(), fault_.message.size(),
                    "%s: joint %d value %.6g limit %.6g", to_string(v.reason), v.joint + 1, v.value,
                    v.limit);
    } else {
      std::snprintf(fault_.message.data(), fault_.message.size(), "%s: value %.6g limit %.6g",
                    to_string(v.reason), v.value, v.limit);
    }
    Event e = make_event(EventKind::fault_latched);
    e.fault = v.reason;
    e.message = fault_.message;
    push_event(e);
    if (is_backend_fault(v.reason) && !hw_.commands_followed_after_error()) {
      begin_stop(true);  // the backend cannot carry the stop: hold the last command
    } else if (motion_ != MotionMode::stopping) {
      // Also one drive's fault on a bus that still works: the healthy axes brake on the
      // jerk-limited stop along the path (no velocity step), the faulted one on its own reaction.
      begin_stop(false);  // a user stop already braking just continues
    }
  }

  // A hook drives the arm while the cycle itself is idle under it.
  bool hook_streaming() const noexcept {
    return hook_ != nullptr && motion_ == MotionMode::idle && hook_->drives_motion();
  }

  Phase current_phase() const noexcept {
    switch (motion_) {
      case MotionMode::sequence:
        return runner_.current_phase();
      case MotionMode::trajectory:
        return trajectory_phase_;
      case MotionMode::stopping:
        return Phase::stopping;
      case MotionMode::idle:
      case MotionMode::holding:
      case MotionMode::streaming:
        return rest_phase_;
    }
    return Phase::idle;
  }

  SafetyState safety_state() const noexcept {
    if (fault_.latched()) {
      return SafetyState::fault;
    }
    return motion_ == MotionMode::stopping ? SafetyState::stopping : SafetyState::ok;
  }

  Event make_event(EventKind kind) const noexcept {
    Event e;
    e.kind = kind;
    e.cycle = cycle_;
    e.t_s = t_s_;
    e.phase = current_phase();
    e.motion_id = motion_id_;
    e.step = motion_ == MotionMode::sequence ? runner_.current_step() : -1;
    return e;
  }

  void push_event(const Event& e) noexcept {
    if (!events_.try_push(e)) {
      events_dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void push_telemetry(const hal::JointState& state, const JointState& previous,
                      std::int64_t latency_ns, std::int64_t compute_ns, bool overrun) noexcept {
    TelemetryRecord& r = record_;
    r.t_s = t_s_;
    r.cycle = cycle_;
    r.phase = static_cast<std::uint8_t>(phase_);
    r.safety = static_cast<std::uint8_t>(safety_state());
    for (int j = 0; j < kNumJoints; ++j) {
      const auto i = static_cast<std::size_t>(j);
      r.q_cmd[i] = last_.q[j];
      r.qd_cmd[i] = last_.qd[j];
      r.qdd_cmd[i] = last_.qdd[j];
      r.q[i] = state.position_rad[j];
      r.qd[i] = state.velocity_rad_s[j];
      // Measured now against what was commanded for it (the previous cycle's command).
      r.follow_err[i] = state.position_rad[j] - previous.q[j];
    }
    const hal::GripperState& gripper = hw_.gripper_state();
    r.gripper_opening_m = gripper.opening_m;
    r.gripper_holding = gripper.holding;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    if (hw_.object_pose(pose)) {
      const Eigen::Quaterniond quat(pose.rotation());
      r.obj = {pose.translation().x(),
               pose.translation().y(),
               pose.translation().z(),
               quat.x(),
               quat.y(),
               quat.z(),
               quat.w()};
    } else {
      r.obj = {};
    }
    r.wakeup_latency_us = static_cast<double>(latency_ns) * 1e-3;
    r.compute_us = static_cast<double>(compute_ns) * 1e-3;
    r.overrun = overrun;
    if (telemetry_ring_.try_push(r)) {
      return;
    }
    if (mode_ == ClockMode::stepped && writer_) {
      // Stepped mode is not real-time: wait for the writer rather than lose a record.
      while (!telemetry_ring_.try_push(r)) {
        std::this_thread::yield();
      }
      return;
    }
    telemetry_dropped_.fetch_add(1, std::memory_order_relaxed);
  }

  void publish_status() noexcept {
    ControllerStatus& s = status_local_;
    s.cycle = cycle_;
    s.t_s = t_s_;
    s.phase = current_phase();
    s.safety = safety_state();
    s.motion = hook_streaming() ? MotionMode::streaming : motion_;
    s.runner = runner_.status();
    s.runner_failure = runner_.failure();
    s.step = runner_.current_step();
    s.motion_id = motion_id_;
    s.last_finished_id = last_finished_id_;
    s.q_cmd = last_.q;
    s.qd_cmd = last_.qd;
    s.q = measured_q_;
    s.gripper = hw_.gripper_state();
    s.fault = fault_;
    s.configured = configured_;
    s.active = active_;
    s.hold = hold_seen_;
    s.contact_tolerated = tolerated_.active;
    status_buffer_.publish(s);
  }

  const config::RobotConfig& robot_;
  const config::ControllerConfig config_;
  hal::HardwareInterface& hw_;
  const std::int64_t period_ns_;
  std::int64_t write_end_ns_ = 0;  ///< end of the last hw.write (control thread)
  SafetySupervisor safety_;

  // Rings and shared state.
  SpscRing<Command> commands_;
  SpscRing<Event> events_;
  SpscRing<TelemetryRecord> telemetry_ring_;
  mutable TripleBuffer<ControllerStatus> status_buffer_;
  mutable std::mutex status_mutex_;
  mutable ControllerStatus status_reader_copy_;
  LoopStats stats_;
  std::atomic<std::uint64_t> telemetry_dropped_{0};
  std::atomic<std::uint64_t> events_dropped_{0};
  std::atomic<std::uint64_t> consumed_id_{0};
  std::atomic<std::uint64_t> in_use_id_{0};
  std::atomic<bool> running_{false};
  std::atomic<bool> go_{false};
  std::promise<RtReport> rt_ready_;
  RealtimeGranted granted_;  ///< written by the control thread before rt_ready_ is set

  // Set-up side.
  std::deque<Owned> owned_;
  std::uint64_t next_id_ = 0;
  std::unique_ptr<TelemetryWriter> writer_;
  std::thread thread_;
  bool configured_ = false;
  bool active_ = false;
  bool armed_ = false;                // hw_ is armed for the crash stop
  std::int64_t active_since_ns_ = 0;  // CLOCK_MONOTONIC at the end of the backend's activation
  bool mode_set_ = false;
  ClockMode mode_ = ClockMode::stepped;
  CycleHook* hook_ = nullptr;

  // Control-thread side.
  std::uint64_t cycle_ = 0;
  double t_s_ = 0.0;            // loop time: the deadline of this cycle
  double motion_s_ = 0.0;       // interpolation clock: cycles run x period
  JointState last_{};           // the last command written
  double last_motion_s_ = 0.0;  // interpolation clock of last_
  JointState hold_{};
  JointVector measured_q_ = JointVector::Zero();
  hal::GripperCommand gripper_cmd_{};
  MotionMode motion_ = MotionMode::idle;
  SequenceRunner runner_;
  const Trajectory* trajectory_ = nullptr;
  Phase trajectory_phase_ = Phase::user_motion;
  Trajectory stop_;
  double motion_start_s_ = 0.0;
  double stop_start_s_ = 0.0;
  std::uint64_t motion_id_ = 0;
  std::uint64_t last_finished_id_ = 0;
  Phase rest_phase_ = Phase::idle;
  Phase phase_ = Phase::idle;
  double phase_start_s_ = 0.0;
  FaultInfo fault_{};
  bool ack_pending_ = false;
  /// Of an acknowledged collision (track_contact, contact_tolerated).
  static constexpr double kContactGoneS = 0.25;
  static constexpr double kContactMarginM = 0.005;
  struct ToleratedContact {
    bool active = false;
    std::array<char, 48> other{};  // the obstacle
    struct Part {
      std::array<char, 32> name{};  // empty: a free slot
      double depth_m = 0.0;         // the baseline depth of this part
    };
    std::array<Part, 12> parts{};
    double absent_s = 0.0;
  };
  ToleratedContact tolerated_{};
  double contact_depth_seen_m_ = 0.0;
  std::uint64_t consecutive_overruns_ = 0;
  TelemetryRecord record_{};
  ControllerStatus status_local_{};
  detail::StandstillHold standstill_;
  hal::HoldState hold_seen_ = hal::HoldState::released;  // the backend's, as of this cycle
  bool waiting_ = false;                                 // waiting_command_ waits for release
  JointVector still_q_ = JointVector::Zero();            // the command of the previous cycle
  Command waiting_command_{};
};

Controller::Controller(const config::RobotConfig& robot, const config::ControllerConfig& config,
                       hal::HardwareInterface& hardware)
    : impl_(std::make_unique<Impl>(robot, config, hardware)) {}
Controller::~Controller() = default;
void Controller::configure() {
  impl_->configure();
}
void Controller::activate() {
  impl_->activate();
}
void Controller::start_realtime() {
  impl_->start_realtime();
}
void Controller::shutdown(double timeout_s) {
  impl_->shutdown(timeout_s);
}
bool Controller::step() {
  return impl_->step();
}
SubmitResult Controller::submit(const MotionSequence& sequence) {
  return impl_->submit_sequence(sequence);
}
SubmitResult Controller::submit(const Trajectory& trajectory, Phase phase) {
  return impl_->submit_trajectory(trajectory, phase);
}
bool Controller::request_stop() {
  return impl_->push_command({CommandKind::stop});
}
bool Controller::acknowledge_fault() {
  return impl_->push_command({CommandKind::acknowledge});
}
bool Controller::command_gripper(const hal::GripperCommand& command) {
  Command c{CommandKind::gripper};
  c.gripper = command;
  return impl_->push_command(c);
}
void Controller::set_cycle_hook(CycleHook* hook) noexcept {
  impl_->set_hook(hook);
}
bool Controller::poll_event(Event& out) {
  return impl_->poll_event(out);
}
ControllerStatus Controller::status() const {
  return impl_->status();
}
StatsReport Controller::statistics() const {
  return impl_->statistics();
}
std::uint64_t Controller::telemetry_rows_written() const noexcept {
  return impl_->telemetry_rows();
}
std::string Controller::telemetry_error() const {
  return impl_->telemetry_error();
}
RealtimeGranted Controller::realtime_granted() const {
  return impl_->realtime_granted();
}
ClockMode Controller::clock_mode() const noexcept {
  return impl_->mode();
}
double Controller::period_s() const noexcept {
  return impl_->period_s();
}

}  // namespace kr210::control
