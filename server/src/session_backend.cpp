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

hal::Status SessionBackend::configure() {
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
  hal::Status status = inner_.activate();
  copy_from_inner();
  command_ = inner_.command();
  gripper_command_ = inner_.gripper_command();
  return status;
}

hal::Status SessionBackend::deactivate() {
  return inner_.deactivate();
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
