// The FCL checker over config's collision model. Broad phase by hand: every shape's world AABB
// is computed in closed form (exact for boxes, cylinders and capsules), pairs whose boxes are
// farther apart than the clearance are skipped, and FCL's narrow phase runs on the rest. The
// floor needs no narrow phase at all: a shape's lowest point is its AABB's minimum z.
#include "kr210/collision/collision.hpp"

#include "kr210/config/collision_model.hpp"

#include <fcl/fcl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace kr210::collision {
namespace {

using config::kRobotParts;
using config::RobotPart;
using config::Shape;
using config::ShapeKind;

constexpr int kHeld = kRobotParts;  // index of the held object in the workspace arrays
constexpr const char* kHeldName = "held_object";
constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(kInfinity);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-kInfinity);
};

// Gap between two boxes (0 when they overlap; a lower bound of the shapes' distance).
double gap(const Aabb& a, const Aabb& b) noexcept {
  const Eigen::Vector3d d =
      (a.min - b.max).cwiseMax(b.min - a.max).cwiseMax(Eigen::Vector3d::Zero());
  return d.norm();
}

// World AABB of `shape` placed at `pose` (the shape's own pose already applied).
Aabb bounds(const Shape& shape, const Pose& pose) noexcept {
  const Eigen::Matrix3d& r = pose.linear();
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();
  switch (shape.kind) {
    case ShapeKind::box:
      extent = r.cwiseAbs() * (0.5 * shape.size_m);
      break;
    case ShapeKind::capsule:
      extent =
          r.col(2).cwiseAbs() * (0.5 * shape.length_m) + Eigen::Vector3d::Constant(shape.radius_m);
      break;
    case ShapeKind::cylinder:
      for (int i = 0; i < 3; ++i) {
        const double axis = r(i, 2);
        extent[i] = std::abs(axis) * 0.5 * shape.length_m +
                    shape.radius_m * std::sqrt(std::max(0.0, 1.0 - axis * axis));
      }
      break;
    case ShapeKind::half_space: {
      Aabb all;
      all.min = Eigen::Vector3d::Constant(-kInfinity);
      all.max = Eigen::Vector3d(kInfinity, kInfinity, pose.translation().z());
      return all;
    }
  }
  return {pose.translation() - extent, pose.translation() + extent};
}

// Separating-axis test of two boxes (Gottschalk's OBB test; Ericson, Real-Time Collision
// Detection 4.4.1): exact, and free of the contact vector FCL's box-box test fills.
bool boxes_overlap(const Eigen::Vector3d& half_a, const Pose& a, const Eigen::Vector3d& half_b,
                   const Pose& b) noexcept {
  const Eigen::Matrix3d r = a.linear().transpose() * b.linear();
  const Eigen::Vector3d t = a.linear().transpose() * (b.translation() - a.translation());
  const Eigen::Matrix3d abs_r = r.cwiseAbs().array() + 1e-12;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(t[i]) > half_a[i] + half_b.dot(abs_r.row(i))) {
      return false;
    }
  }
  for (int j = 0; j < 3; ++j) {
    if (std::abs(t.dot(r.col(j))) > half_a.dot(abs_r.col(j)) + half_b[j]) {
      return false;
    }
  }
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3;
    const int i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3;
      const int j2 = (j + 2) % 3;
      const double ra = half_a[i1] * abs_r(i2, j) + half_a[i2] * abs_r(i1, j);
      const double rb = half_b[j1] * abs_r(i, j2) + half_b[j2] * abs_r(i, j1);
      if (std::abs(t[i2] * r(i1, j) - t[i1] * r(i2, j)) > ra + rb) {
        return false;
      }
    }
  }
  return true;
}

std::shared_ptr<fcl::CollisionGeometryd> geometry(const Shape& shape) {
  switch (shape.kind) {
    case ShapeKind::box:
      return std::make_shared<fcl::Boxd>(shape.size_m.x(), shape.size_m.y(), shape.size_m.z());
    case ShapeKind::capsule:
      return std::make_shared<fcl::Capsuled>(shape.radius_m, shape.length_m);
    case ShapeKind::cylinder:
      return std::make_shared<fcl::Cylinderd>(shape.radius_m, shape.length_m);
    case ShapeKind::half_space:
      return nullptr;  // the floor: handled through the AABBs
  }
  return nullptr;
}

}  // namespace

struct World::Impl {
  config::RobotConfig robot;
  std::array<Shape, kRobotParts> part_shapes{};
  std::array<std::shared_ptr<fcl::CollisionGeometryd>, kRobotParts + 1> part_geometry{};
  Shape held_shape;
  double gap_at_zero_m = 0.12;

  struct SceneObject {
    std::string name;
    Shape shape;
    bool floor = false;  // the z = 0 half space
    std::shared_ptr<fcl::CollisionGeometryd> geometry;
    Aabb box;
  };
  std::vector<SceneObject> scene;
  std::vector<std::array<int, 2>> self_pairs;
};

World::World(const config::RobotConfig& robot, const config::SceneConfig& scene)
    : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.robot = robot;
  w.gap_at_zero_m = robot.gripper.gap_at_zero_m;
  w.part_shapes = config::robot_shapes(robot);
  for (int i = 0; i < kRobotParts; ++i) {
    w.part_geometry[static_cast<std::size_t>(i)] =
        geometry(w.part_shapes[static_cast<std::size_t>(i)]);
  }
  w.held_shape.kind = ShapeKind::cylinder;
  w.held_shape.radius_m = scene.target.radius_m;
  w.held_shape.length_m = scene.target.length_m;
  w.part_geometry[kHeld] = geometry(w.held_shape);
  for (const config::SceneShape& s : config::scene_shapes(scene)) {
    Impl::SceneObject object;
    object.name = s.name;
    object.shape = s.shape;
    object.floor = s.shape.kind == ShapeKind::half_space;
    if (object.floor && !s.shape.pose.linear().isIdentity()) {
      throw std::invalid_argument("collision: only a horizontal floor is supported");
    }
    object.geometry = geometry(s.shape);
    object.box = bounds(s.shape, s.shape.pose);
    w.scene.push_back(std::move(object));
  }
  for (const config::PartPair& pair : robot.collision.self_pairs) {
    w.self_pairs.push_back({static_cast<int>(pair.a), static_cast<int>(pair.b)});
  }
}

World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

int World::scene_shape_count() const noexcept {
  return static_cast<int>(impl_->scene.size());
}

const std::string& World::scene_shape_name(int index) const {
  return impl_->scene.at(static_cast<std::size_t>(index)).name;
}

struct Checker::Workspace {
  std::array<Pose, kRobotParts + 1> poses{};
  std::array<Aabb, kRobotParts + 1> boxes{};
  fcl::DistanceRequestd distance_request;
  fcl::DistanceResultd distance_result;
  fcl::DistanceRequestd signed_request;
};

namespace {

// One query over the world: `mode` decides what a pair costs and when to stop.
enum class Mode : std::uint8_t { first_within_clearance, smallest_distance };

class Query {
 public:
  Query(const World::Impl& world, Checker::Workspace& ws) noexcept : w_(world), ws_(ws) {}

  void place(const JointVector& q, double opening_m, const Pose* held) noexcept {
    const double finger_q = 0.5 * (w_.gap_at_zero_m - opening_m);
    std::array<Pose, kRobotParts> poses;
    config::robot_shape_poses(w_.robot, w_.part_shapes, q, finger_q, poses);
    for (int i = 0; i < kRobotParts; ++i) {
      const auto idx = static_cast<std::size_t>(i);
      ws_.poses[idx] = poses[idx];
      ws_.boxes[idx] = bounds(w_.part_shapes[idx], poses[idx]);
    }
    held_ = held != nullptr;
    if (held_) {
      const auto gripper = static_cast<std::size_t>(RobotPart::gripper);
      // The gripper shape is centred on gripper_link (its pose there is the identity).
      const Pose gripper_link = poses[gripper] * w_.part_shapes[gripper].pose.inverse();
      ws_.poses[kHeld] = gripper_link * *held;
      ws_.boxes[kHeld] = bounds(w_.held_shape, ws_.poses[kHeld]);
    }
  }

  Contact run(Mode mode, double clearance_m) noexcept {
    mode_ = mode;
    clearance_ = clearance_m;
    best_ = Contact{};
    // Moving parts against the scene (base_link is part of the static world).
    for (int p = 1; p < kRobotParts + 1; ++p) {
      if (p == kHeld && !held_) {
        break;
      }
      for (const World::Impl::SceneObject& object : w_.scene) {
        if (test_scene(p, object)) {
          return best_;
        }
      }
    }
    for (const auto& pair : w_.self_pairs) {
      if (test_parts(pair[0], pair[1])) {
        return best_;
      }
    }
    if (held_) {
      for (int p = 0; p <= static_cast<int>(RobotPart::link_6); ++p) {
        if (test_parts(kHeld, p)) {
          return best_;
        }
      }
    }
    return best_;
  }

 private:
  static const char* name_of(int part) noexcept {
    return part == kHeld ? kHeldName : config::part_name(part);
  }

  const Shape& shape_of(int part) const noexcept {
    return part == kHeld ? w_.held_shape : w_.part_shapes[static_cast<std::size_t>(part)];
  }

  // The cull distance: pairs whose AABBs are at least this far apart cannot matter.
  double cull() const noexcept {
    return mode_ == Mode::first_within_clearance ? clearance_ : best_.distance_m;
  }

  // Records a pair at signed distance d; true when the query is over.
  bool record(const char* part, const char* other, double d) noexcept {
    if (mode_ == Mode::first_within_clearance) {
      const bool hit = d < clearance_ || (clearance_ <= 0.0 && d <= 0.0);
      if (hit) {
        best_ = {true, part, other, d};
      }
      return hit;
    }
    if (d < best_.distance_m) {
      best_ = {d < 0.0, part, other, d};
    }
    return false;
  }

  bool test_scene(int p, const World::Impl::SceneObject& object) noexcept {
    const auto idx = static_cast<std::size_t>(p);
    const Aabb& box = ws_.boxes[idx];
    if (object.floor) {
      // Exact: the lowest point of a box, cylinder or capsule is its AABB's minimum.
      const double d = box.min.z() - object.box.max.z();
      if (d >= cull()) {
        return false;
      }
      return record(name_of(p), object.name.c_str(), d);
    }
    if (gap(box, object.box) >= cull() && !(cull() <= 0.0 && gap(box, object.box) <= 0.0)) {
      return false;
    }
    return narrow(name_of(p), shape_of(p), *w_.part_geometry[idx], ws_.poses[idx],
                  object.name.c_str(), object.shape, *object.geometry, object.shape.pose);
  }

  bool test_parts(int a, int b) noexcept {
    const auto ia = static_cast<std::size_t>(a);
    const auto ib = static_cast<std::size_t>(b);
    const double g = gap(ws_.boxes[ia], ws_.boxes[ib]);
    if (g >= cull() && !(cull() <= 0.0 && g <= 0.0)) {
      return false;
    }
    return narrow(name_of(a), shape_of(a), *w_.part_geometry[ia], ws_.poses[ia], name_of(b),
                  shape_of(b), *w_.part_geometry[ib], ws_.poses[ib]);
  }

  // One pair that survived the AABB cull. Boxes against boxes by the separating-axis test;
  // every distance, and the overlap of other shapes, by FCL's own GJK (unsigned: -1 when the
  // shapes overlap). Neither allocates; FCL's collide() would (its EPA runs on every overlap).
  bool narrow(const char* name_a, const Shape& sa, const fcl::CollisionGeometryd& a, const Pose& pa,
              const char* name_b, const Shape& sb, const fcl::CollisionGeometryd& b,
              const Pose& pb) noexcept {
    const bool boxes = sa.kind == ShapeKind::box && sb.kind == ShapeKind::box;
    const bool need_distance = mode_ == Mode::smallest_distance || clearance_ > 0.0;
    if (boxes && boxes_overlap(0.5 * sa.size_m, pa, 0.5 * sb.size_m, pb)) {
      return penetrating(name_a, a, pa, name_b, b, pb);
    }
    if (boxes && !need_distance) {
      return false;
    }
    ws_.distance_result.clear();
    const double d = fcl::distance(&a, pa, &b, pb, ws_.distance_request, ws_.distance_result);
    if (d < 0.0) {
      return penetrating(name_a, a, pa, name_b, b, pb);
    }
    return record(name_a, name_b, d);
  }

  bool penetrating(const char* name_a, const fcl::CollisionGeometryd& a, const Pose& pa,
                   const char* name_b, const fcl::CollisionGeometryd& b, const Pose& pb) noexcept {
    if (mode_ == Mode::first_within_clearance) {
      return record(name_a, name_b, -0.0);
    }
    // The depth: FCL's libccd EPA (it allocates; only penetrating pairs get here).
    ws_.distance_result.clear();
    const double d = fcl::distance(&a, pa, &b, pb, ws_.signed_request, ws_.distance_result);
    return record(name_a, name_b, std::min(-0.0, d));
  }

  const World::Impl& w_;
  Checker::Workspace& ws_;
  Mode mode_ = Mode::first_within_clearance;
  double clearance_ = 0.0;
  bool held_ = false;
  Contact best_{};
};

}  // namespace

Checker::Checker(const World& world) : world_(&world), ws_(std::make_unique<Workspace>()) {
  // FCL's own GJK works on the shapes in place; its libccd path allocates a ccd object per
  // shape and query (the signed distance of a penetrating pair still takes that path).
  ws_->distance_request.gjk_solver_type = fcl::GST_INDEP;
  ws_->distance_request.enable_nearest_points = false;
  ws_->distance_request.enable_signed_distance = false;
  ws_->signed_request.gjk_solver_type = fcl::GST_LIBCCD;
  ws_->signed_request.enable_nearest_points = false;
  ws_->signed_request.enable_signed_distance = true;
}

Checker::~Checker() = default;
Checker::Checker(Checker&&) noexcept = default;
Checker& Checker::operator=(Checker&&) noexcept = default;

Contact Checker::check(const JointVector& q, double gripper_opening_m,
                       const Pose* held_object_in_gripper, double clearance_m) noexcept {
  Query query(world_->impl(), *ws_);
  query.place(q, gripper_opening_m, held_object_in_gripper);
  return query.run(Mode::first_within_clearance, std::max(0.0, clearance_m));
}

bool Checker::is_free(const JointVector& q, double gripper_opening_m,
                      const Pose* held_object_in_gripper, double clearance_m) noexcept {
  return !check(q, gripper_opening_m, held_object_in_gripper, clearance_m).collides;
}

Contact Checker::distance(const JointVector& q, double gripper_opening_m,
                          const Pose* held_object_in_gripper) noexcept {
  Query query(world_->impl(), *ws_);
  query.place(q, gripper_opening_m, held_object_in_gripper);
  return query.run(Mode::smallest_distance, 0.0);
}

}  // namespace kr210::collision
