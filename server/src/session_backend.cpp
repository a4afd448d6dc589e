#include "kr210/server/session_backend.hpp"

namespace kr210::server {

void SessionBackend::copy_from_inner() noexcept {
  state_ = inner_.state();
  gripper_state_ = inner_.gripper_state();
  collision_ = inner_.collision();
  ObjectTruth truth;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  if (inner_.object_pose(pose)) {
    truth.known = true;
    truth.position_m = pose.translation();
    truth.orientation = Eigen::Quaterniond(pose.rotation());
  }
  truth_.publish(truth);
}

namespace {
const char* const kBusy =
    "another controller runs or is still stopping on this backend (one controller per backend: "
    "wait for the disable to finish)";
}  // namespace

hal::Status SessionBackend::configure() {
  // A Controller being built while another one still owns the backend (its loop reads and writes
  // the inner backend, or its stop is not over) must not touch it: not even a copy of its state.
  if (owned_.load()) {
    return hal::Status::failure(kBusy);
  }
  if (!configured_) {
    hal::Status status = inner_.configure();
    if (!status.ok) {
      return status;
    }
    configured_ = true;
  }
  copy_from_inner();
  return hal::Status::success();
}

hal::Status SessionBackend::activate() {
  bool free = false;
  if (!owned_.compare_exchange_strong(free, true)) {
    return hal::Status::failure(kBusy);  // never a second loop (its NMT start, its SYNC) beside it
  }
  hal::Status status = inner_.activate();
  if (!status.ok) {
    owned_.store(false);
    return status;
  }
  copy_from_inner();
  command_ = inner_.command();
  gripper_command_ = inner_.gripper_command();
  return status;
}

hal::Status SessionBackend::deactivate() {
  hal::Status status = inner_.deactivate();
  owned_.store(false);  // the owner's loop has ended (Controller::shutdown joins it first)
  return status;
}

bool SessionBackend::emergency_stop() noexcept {
  halt_cycle();
  return inner_.emergency_stop();
}

hal::Status SessionBackend::shutdown() {
  configured_ = false;
  return inner_.shutdown();
}

hal::ReturnType SessionBackend::read(hal::Duration time, hal::Duration period) noexcept {
  const hal::ReturnType r = inner_.read(time, period);
  copy_from_inner();
  if (r != hal::ReturnType::ok) {
    set_error("%s", inner_.error_message());
  }
  return r;
}

hal::ReturnType SessionBackend::write(hal::Duration time, hal::Duration period) noexcept {
  inner_.command() = command_;
  inner_.gripper_command() = gripper_command_;
  const hal::ReturnType r = inner_.write(time, period);
  if (r != hal::ReturnType::ok) {
    set_error("%s", inner_.error_message());
  }
  return r;
}

ObjectTruth SessionBackend::object_truth() noexcept {
  (void)truth_.read(truth_read_);
  return truth_read_;
}

}  // namespace kr210::server
