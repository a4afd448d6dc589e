// The gripper, finger and held-cylinder boxes against the shelf boxes and the floor.
#include "scene_check.hpp"

#include "kr210/kinematics/kinematics.hpp"

#include <array>
#include <cmath>

namespace kr210::control::detail {
namespace {

/// A box with any orientation: centre, rotation (columns = box axes), half sizes.
struct OrientedBox {
  Eigen::Vector3d center;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d half;
};

// Separating-axis test of an oriented box against an axis-aligned one grown by `margin`
// (Ericson, Real-Time Collision Detection, 4.4.1, with the AABB as box A).
bool overlaps(const OrientedBox& b, const config::AlignedBox& box, double margin) noexcept {
  const Eigen::Vector3d a = 0.5 * box.size_m + Eigen::Vector3d::Constant(margin);
  const Eigen::Vector3d t = b.center - box.center_m;
  const Eigen::Matrix3d& r = b.rotation;  // r(i, j) = A_i . B_j with A the world axes
  const Eigen::Matrix3d abs_r = r.cwiseAbs().array() + 1e-12;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(t[i]) > a[i] + b.half.dot(abs_r.row(i))) {
      return false;
    }
  }
  for (int j = 0; j < 3; ++j) {
    if (std::abs(t.dot(r.col(j))) > a.dot(abs_r.col(j)) + b.half[j]) {
      return false;
    }
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3;
    const int i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3;
      const int j2 = (j + 2) % 3;
      const double ra = a[i1] * abs_r(i2, j) + a[i2] * abs_r(i1, j);
      const double rb = b.half[j1] * abs_r(i, j2) + b.half[j2] * abs_r(i, j1);
      if (std::abs(t[i2] * r(i1, j) - t[i1] * r(i2, j)) > ra + rb) {
        return false;
      }
    }
  }
  return true;
}

constexpr std::array<const char*, 4> kPartNames = {"gripper", "right finger", "left finger",
                                                   "held cylinder"};

}  // namespace

SceneCheck::SceneCheck(const config::RobotConfig& robot, const config::SceneConfig& scene)
    : robot_(robot),
      scene_(scene),
      boxes_(scene.shelf.boxes()),
      boards_(scene.shelf.board_tops_m.size()) {}

int SceneCheck::first_contact(const kinematics::JointVector& q, const Carry& carry,
                              double clearance_m, int& obstacle) const noexcept {
  const auto& gripper = robot_.gripper;
  const auto& target = scene_.target;
  const kinematics::Pose g = kinematics::forward(robot_.model, q);
  const Eigen::Matrix3d& r = g.linear();
  const std::array<OrientedBox, 4> parts{{
      {g.translation(), r, 0.5 * gripper.base_box_m},
      {g * (gripper.right_finger_origin_m + carry.finger_q_m * Eigen::Vector3d::UnitY()), r,
       0.5 * gripper.finger_box_m},
      {g * (gripper.left_finger_origin_m - carry.finger_q_m * Eigen::Vector3d::UnitY()), r,
       0.5 * gripper.finger_box_m},
      {g * carry.object_in_gripper.translation(), r * carry.object_in_gripper.linear(),
       Eigen::Vector3d(target.radius_m, target.radius_m, 0.5 * target.length_m)},
  }};
  const int count = carry.holding ? 4 : 3;
  for (int p = 0; p < count; ++p) {
    const auto& part = parts[static_cast<std::size_t>(p)];
    for (std::size_t o = 0; o < boxes_.size(); ++o) {
      if (overlaps(part, boxes_[o], clearance_m)) {
        obstacle = static_cast<int>(o);
        return p;
      }
    }
    // The floor (z = 0): the lowest corner of the box.
    const double reach = part.half.dot(part.rotation.row(2).cwiseAbs());
    if (part.center.z() - reach < clearance_m) {
      obstacle = -1;
      return p;
    }
  }
  return -1;
}

bool SceneCheck::is_free(const kinematics::JointVector& q, const Carry& carry,
                         double clearance_m) const noexcept {
  int obstacle = 0;
  return first_contact(q, carry, clearance_m, obstacle) < 0;
}

std::optional<Contact> SceneCheck::check(const kinematics::JointVector& q, const Carry& carry,
                                         double clearance_m) const {
  int obstacle = 0;
  const int part = first_contact(q, carry, clearance_m, obstacle);
  if (part < 0) {
    return std::nullopt;
  }
  Contact contact;
  contact.part = kPartNames[static_cast<std::size_t>(part)];
  const auto o = static_cast<std::size_t>(obstacle);
  contact.obstacle = obstacle < 0  ? std::string("floor")
                     : o < boards_ ? "board " + std::to_string(o + 1)
                                   : "upright " + std::to_string(o - boards_ + 1);
  return contact;
}

}  // namespace kr210::control::detail
