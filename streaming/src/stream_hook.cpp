#include "kr210/streaming/stream_hook.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kr210::streaming {
namespace {

[[noreturn]] void refuse(const char* field, double value, const char* range) {
  throw std::invalid_argument(std::string("streaming: ") + field + " = " + std::to_string(value) +
                              " is outside " + range);
}

// Sender timestamps further apart than this are not one stream's consecutive targets.
constexpr double kMaxTargetGapS = 0.1;

}  // namespace

void validate(const StreamConfig& c) {
  if (c.timeout_cycles < 1 || c.timeout_cycles > 100000) {
    refuse("timeout_cycles", c.timeout_cycles, "1 .. 100000");
  }
  if (!(c.speed_fraction > 0.0 && c.speed_fraction <= 1.0)) {
    refuse("speed_fraction", c.speed_fraction, "(0, 1]");
  }
  if (!(c.extrapolate_max_s >= 0.0 && c.extrapolate_max_s <= 0.1)) {
    refuse("extrapolate_max_s", c.extrapolate_max_s, "[0, 0.1] s");
  }
  if (!(c.max_target_jump_rad > 0.0 && c.max_target_jump_rad <= 2.0 * M_PI)) {
    refuse("max_target_jump_rad", c.max_target_jump_rad, "(0, 2 pi] rad");
  }
  if (c.ring_capacity < 2 || c.ring_capacity > 4096 ||
      (c.ring_capacity & (c.ring_capacity - 1)) != 0) {
    refuse("ring_capacity", c.ring_capacity, "a power of two in 2 .. 4096");
  }
}

StreamHook::StreamHook(const kinematics::RobotModel& model, const StreamConfig& config)
    : model_(model),
      config_((validate(config), config)),
      ik_(model_),
      ring_(static_cast<std::size_t>(config.ring_capacity)) {
  tracker_.set_limits(model_.limits, config_.speed_fraction);
}

LoopSideState StreamHook::snapshot() const {
  std::lock_guard<std::mutex> lock(reader_mutex_);
  published_.read(reader_copy_);
  return reader_copy_;
}

bool StreamHook::to_joints(const Target& target, JointVector& out) noexcept {
  const auto& v = target.value;
  const JointVector& seed = tracker_.state().q;
  if (target.type == TargetType::query) {
    return false;  // the receiver answers queries itself; never a target
  }
  if (target.type == TargetType::joint) {
    for (int j = 0; j < kNumJoints; ++j) {
      out[j] = v[static_cast<std::size_t>(j)];
    }
    if ((out.array() < model_.limits.lower_rad.array()).any() ||
        (out.array() > model_.limits.upper_rad.array()).any()) {
      return false;
    }
  } else {
    kinematics::Pose pose = kinematics::Pose::Identity();
    pose.linear() = kinematics::rotation_from_rpy(v[3], v[4], v[5]);
    pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    if (ik_.solve(pose, seed, ik_result_) != kinematics::IkStatus::ok) {
      return false;
    }
    const std::optional<int> best = kinematics::select_nearest(model_, ik_result_, seed);
    if (!best) {
      return false;
    }
    out = ik_result_.solutions[static_cast<std::size_t>(*best)].q;
  }
  // No branch flips: consecutive targets of a stream stay close in every joint, and its first one
  // close to where the stream starts.
  const JointVector& previous = have_previous_ ? ref_q_ : seed;
  return (out - previous).cwiseAbs().maxCoeff() <= config_.max_target_jump_rad;
}

void StreamHook::take(const TargetSample& sample, double t_s) noexcept {
  JointVector q;
  if (!to_joints(sample.target, q)) {
    ++local_.rejected;
    return;
  }
  ++local_.taken;
  local_.last_sequence = sample.target.sequence;
  // Velocity feed-forward from the last two targets, timed by the sender's clock if it gave one.
  JointVector qd = JointVector::Zero();
  if (have_previous_ && !sample.target.final_target) {
    double dt = t_s - ref_t_s_;
    if (sample.target.sender_time_ns != 0 && ref_sender_ns_ != 0) {
      dt = static_cast<double>(
               static_cast<std::int64_t>(sample.target.sender_time_ns - ref_sender_ns_)) *
           1e-9;
    }
    if (dt > 0.0 && dt < kMaxTargetGapS) {
      qd = (q - ref_q_) / dt;
    }
  }
  ref_q_ = q;
  ref_qd_ = qd;
  ref_t_s_ = t_s;
  ref_sender_ns_ = sample.target.sender_time_ns;
  have_previous_ = true;
  final_ = sample.target.final_target;
}

control::HookResult StreamHook::update(const control::CycleContext& ctx,
                                       const hal::JointState& measured,
                                       control::JointState& setpoint) noexcept {
  if (ctx.cycle == 0) {
    // A new controller (an enable): nothing of an earlier one carries over, and whatever waited
    // in the ring meanwhile arrived before it.
    engaged_ = false;
    released_ = false;
    final_ = false;
    have_previous_ = false;
    quiet_cycles_ = 0;
  }
  const auto max_age_ns =
      static_cast<std::int64_t>(static_cast<double>(config_.timeout_cycles) * ctx.period_s * 1e9);
  TargetSample newest;
  bool fresh = false;
  TargetSample sample;
  while (ring_.try_pop(sample)) {
    if (ctx.now_ns != 0 && (sample.received_ns < ctx.active_since_ns ||
                            ctx.now_ns - sample.received_ns > max_age_ns)) {
      ++local_.stale;  // before the enable, or waited too long: never followed
      continue;
    }
    newest = sample;
    fresh = true;
  }
  quiet_cycles_ = fresh ? 0 : quiet_cycles_ + 1;
  control::HookResult verdict;

  const bool controller_free =
      ctx.motion == control::MotionMode::idle && ctx.safety == control::SafetyState::ok;
  if (engaged_ && !controller_free) {
    engaged_ = false;  // a stop, a fault or another motion took over
    released_ = true;
  }
  if (released_ && quiet_cycles_ >= config_.timeout_cycles) {
    released_ = false;  // the stream paused: the next one may start
  }
  if (!engaged_ && !released_ && controller_free && fresh) {
    const control::JointState& start = ctx.last_command != nullptr ? *ctx.last_command : setpoint;
    tracker_.reset(start);
    have_previous_ = false;
    JointVector first;
    if (!to_joints(newest.target, first)) {
      ++local_.rejected;  // not reachable from here: it starts nothing
      fresh = false;
    }
  }
  if (!engaged_ && !released_ && controller_free && fresh) {
    engaged_ = true;
    final_ = false;
    have_previous_ = false;
    ++local_.streams;
    const control::JointState& start = ctx.last_command != nullptr ? *ctx.last_command : setpoint;
    ref_q_ = start.q;
    ref_qd_.setZero();
    ref_t_s_ = ctx.t_s;
    local_.cycles_without_target = 0;
  }

  if (engaged_) {
    if (fresh) {
      take(newest, ctx.t_s);
      local_.cycles_without_target = 0;
    } else {
      ++local_.cycles_without_target;
    }
    if (!final_ && local_.cycles_without_target >= config_.timeout_cycles) {
      engaged_ = false;
      released_ = true;
      ++local_.timeouts;
      verdict.fault = {control::FaultReason::stream_timeout, -1,
                       static_cast<double>(local_.cycles_without_target),
                       static_cast<double>(config_.timeout_cycles)};
      verdict.message = "no target from the real-time peer";
    } else {
      const double age = ctx.t_s - ref_t_s_;
      const bool moving = age < config_.extrapolate_max_s;
      const double ahead = std::clamp(age, 0.0, config_.extrapolate_max_s);
      local_.q_ref = ref_q_ + ref_qd_ * ahead;
      JointVector rv = moving ? ref_qd_ : JointVector::Zero();
      // The extrapolation never leads beyond a position limit (targets are within them).
      for (int j = 0; j < kNumJoints; ++j) {
        const double lo = model_.limits.lower_rad[j];
        const double hi = model_.limits.upper_rad[j];
        if (local_.q_ref[j] <= lo || local_.q_ref[j] >= hi) {
          local_.q_ref[j] = std::clamp(local_.q_ref[j], lo, hi);
          rv[j] = 0.0;
        }
      }
      const control::JointState& next = tracker_.step(local_.q_ref, rv, ctx.period_s);
      setpoint = next;
      if (final_ && tracker_.time_to_target_s() == 0.0 && next.qd.isZero(0.0) &&
          next.qdd.isZero(0.0)) {
        engaged_ = false;  // at rest on the final target: hand back to the controller
        released_ = true;
      }
    }
  }
  publish(ctx, measured);
  return verdict;
}

void StreamHook::publish(const control::CycleContext& ctx,
                         const hal::JointState& measured) noexcept {
  LoopSideState& s = local_;
  s.valid = true;
  s.cycle = ctx.cycle;
  s.t_s = ctx.t_s;
  s.safety = static_cast<std::uint8_t>(ctx.safety);
  s.fault = static_cast<std::uint8_t>(ctx.fault);
  if (ctx.safety == control::SafetyState::fault) {
    s.mode = PlaneMode::fault;
  } else if (engaged_) {
    s.mode = PlaneMode::streaming;
  } else {
    s.mode = released_ ? PlaneMode::released : PlaneMode::waiting;
  }
  s.q = measured.position_rad;
  s.qd = measured.velocity_rad_s;
  s.q_cmd = engaged_ ? tracker_.state().q
                     : (ctx.last_command != nullptr ? ctx.last_command->q : JointVector::Zero());
  published_.publish(s);
}

}  // namespace kr210::streaming
