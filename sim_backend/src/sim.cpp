#include "kr210/sim_backend/sim.hpp"

#include "kr210/config/collision_model.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace kr210::sim {
namespace {

constexpr int kArm = hal::kNumJoints;
constexpr int kMaxContactsPerPair = 4;
constexpr double kGravity = 9.81;  // [m/s^2]
// The finger coupling (the gripper's mechanism) is this much stronger than the drive force.
constexpr double kCouplingForceFactor = 3.0;

void init_ode_once() {
  static std::once_flag flag;
  std::call_once(flag, [] { dInitODE2(0); });
}

double wrap_pi(double angle) noexcept {
  return std::remainder(angle, 2.0 * std::numbers::pi);
}

void set_body_pose(dBodyID body, const Eigen::Vector3d& p, const Eigen::Matrix3d& r) {
  dBodySetPosition(body, p.x(), p.y(), p.z());
  dMatrix3 m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      m[4 * i + j] = r(i, j);
    }
    m[4 * i + 3] = 0.0;
  }
  dBodySetRotation(body, m);
  dBodySetLinearVel(body, 0, 0, 0);
  dBodySetAngularVel(body, 0, 0, 0);
}

Eigen::Vector3d to_eigen(const dReal* v) {
  return {v[0], v[1], v[2]};
}

// Which surface a geom is (friction, and whether a contact is a collision).
enum class Surface : std::uint8_t {
  shelf = 1,
  bin,
  ground,
  obstacle,
  object,
  finger_right,
  finger_left,
  gripper,
  link,  // base_link .. link_6
};

// What a geom is; its data pointer points at one of these (kept in World::geom_info).
struct GeomInfo {
  Surface surface = Surface::shelf;
  int part = -1;          // config::RobotPart index for robot geoms, else -1
  const char* name = "";  // the collision model's name ("link_3", "shelf.board_2", "object")
};

// ODE category bits: the space skips a pair unless one side's category is in the other's mask.
constexpr unsigned long kCatScene = 1;
constexpr unsigned long kCatBase = 2;  // base_link: static, part of the robot
constexpr unsigned long kCatMoving = 4;
constexpr unsigned long kCatObject = 8;

bool is_scene(Surface s) noexcept {
  return s == Surface::shelf || s == Surface::bin || s == Surface::ground || s == Surface::obstacle;
}

void copy_name(std::array<char, 32>& out, const char* in) noexcept {
  std::snprintf(out.data(), out.size(), "%s", in);
}
void copy_name(std::array<char, 48>& out, const char* in) noexcept {
  std::snprintf(out.data(), out.size(), "%s", in);
}

void set_geom_rotation(dGeomID geom, const Eigen::Matrix3d& r, bool offset) {
  dMatrix3 m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      m[4 * i + j] = r(i, j);
    }
    m[4 * i + 3] = 0.0;
  }
  if (offset) {
    dGeomSetOffsetRotation(geom, m);
  } else {
    dGeomSetRotation(geom, m);
  }
}

// An ODE geom for a shape of the collision model (not yet placed).
dGeomID create_geom(dSpaceID space, const config::Shape& shape) {
  switch (shape.kind) {
    case config::ShapeKind::box:
      return dCreateBox(space, shape.size_m.x(), shape.size_m.y(), shape.size_m.z());
    case config::ShapeKind::capsule:
      return dCreateCapsule(space, shape.radius_m, shape.length_m);
    case config::ShapeKind::cylinder:
      return dCreateCylinder(space, shape.radius_m, shape.length_m);
    case config::ShapeKind::half_space: {
      const Eigen::Vector3d n = shape.pose.linear().col(2);
      return dCreatePlane(space, n.x(), n.y(), n.z(), n.dot(shape.pose.translation()));
    }
  }
  return nullptr;
}

}  // namespace

struct SimBackend::World {
  dWorldID world = nullptr;
  dSpaceID static_space = nullptr;
  dSpaceID robot_space = nullptr;  // base_link, the links, the gripper and the fingers
  dJointGroupID contact_group = nullptr;
  std::array<dBodyID, kArm> links{};
  std::array<dJointID, kArm> hinges{};
  std::array<dJointFeedback, kArm> hinge_feedback{};
  // Centre of mass of each link body in its link frame (the body origin is the COM).
  std::array<Eigen::Vector3d, kArm> com_in_link{};
  std::array<dBodyID, 2> fingers{};
  std::array<dJointID, 2> sliders{};
  std::array<dJointFeedback, 2> slider_feedback{};
  std::array<dGeomID, 2> finger_geoms{};
  std::vector<dGeomID> robot_geoms;  // in robot_space (destroyed with it)
  std::vector<GeomInfo> geom_info;   // reserved up front: geoms point into it
  std::vector<std::string> scene_names;
  // Self-collision pairs that are checked (config collision.self_pairs), by RobotPart index.
  std::array<std::array<bool, config::kRobotParts>, config::kRobotParts> self_checked{};
  dBodyID object = nullptr;
  dGeomID object_geom = nullptr;
  bool object_present = false;

  // Drive state.
  std::array<double, kArm> q_rad{};    // unwrapped measured position
  std::array<double, kArm> raw_rad{};  // last raw hinge angle in (-pi, pi]
  std::array<double, kArm> torque_limit_nm{};
  double finger_target_m = 0.0;
  hal::GripperAction action = hal::GripperAction::open;
  hal::GripperAction last_command = hal::GripperAction::hold;
  double stopped_time_s = 0.0;
  double gap_rate_m_s = 0.0;  // low-passed closing speed of the finger gap
  bool done = false;
  bool holding = false;
  double grasp_gap_m = 0.0;  // finger gap when the grasp was detected
  double grip_force_n = 0.0;
  std::array<int, 2> finger_contacts{};
  std::array<int, 2> finger_contacts_step{};

  // Collisions (robot against the scene, the object or itself) since the last read.
  bool collided = false;       // in the steps since the last read
  bool colliding = false;      // in the last step
  bool was_colliding = false;  // in the step before
  std::uint64_t collision_events = 0;
  const char* collision_part = "";
  const char* collision_other = "";
  double collision_depth_m = 0.0;
  Eigen::Vector3d collision_position = Eigen::Vector3d::Zero();
  std::int64_t collision_contacts = 0;  // contact points of collisions over the run

  // Contact generation scratch (no allocation on the cycle).
  std::array<dContactGeom, kMaxContactsPerPair> contact_geoms{};
  double contact_erp = 0.4;
  double contact_cfm = 1e-6;
  double object_mu = 1.0;
  double shelf_mu = 0.6;
  double bin_mu = 0.6;
  double finger_mu = 1.0;
  double obstacle_mu = 0.6;
  double link_mu = 0.5;
  double rolling_m = 0.002;

  // Clock.
  std::int64_t steps = 0;
  double step_s = 0.001;
  std::chrono::steady_clock::time_point last_write{};
  double carry_s = 0.0;

  World() = default;
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  ~World() {
    if (contact_group != nullptr) {
      dJointGroupDestroy(contact_group);
    }
    if (static_space != nullptr) {
      dSpaceDestroy(static_space);  // destroys the static geoms with it
    }
    if (robot_space != nullptr) {
      dSpaceDestroy(robot_space);
    }
    if (object_geom != nullptr) {
      dGeomDestroy(object_geom);
    }
    if (world != nullptr) {
      dWorldDestroy(world);  // bodies and joints
    }
  }

  double mu_of(Surface surface) const noexcept {
    switch (surface) {
      case Surface::shelf:
        return shelf_mu;
      case Surface::bin:
      case Surface::ground:
        return bin_mu;
      case Surface::obstacle:
        return obstacle_mu;
      case Surface::finger_right:
      case Surface::finger_left:
      case Surface::gripper:
        return finger_mu;
      case Surface::link:
        return link_mu;
      case Surface::object:
        return object_mu;
    }
    return 0.5;
  }

  static const GeomInfo& info(dGeomID geom) noexcept {
    return *static_cast<const GeomInfo*>(dGeomGetData(geom));
  }

  // A robot part's contact that is not part of the job: anything of the robot against the scene
  // or against itself, and the links (not the gripper or the fingers) against the object.
  static bool is_collision(const GeomInfo& a, const GeomInfo& b) noexcept {
    const bool robot_a = a.part >= 0;
    const bool robot_b = b.part >= 0;
    if (robot_a && robot_b) {
      return true;  // only checked self pairs get here
    }
    if (!robot_a && !robot_b) {
      return false;  // the object on the scene
    }
    const GeomInfo& robot = robot_a ? a : b;
    const GeomInfo& other = robot_a ? b : a;
    if (other.surface == Surface::object) {
      return robot.surface == Surface::link && robot.part != 0;  // the base may carry it
    }
    return true;
  }

  void add_contacts(dGeomID a, dGeomID b) noexcept {
    const int n = dCollide(a, b, kMaxContactsPerPair, contact_geoms.data(), sizeof(dContactGeom));
    if (n <= 0) {
      return;
    }
    const GeomInfo& ia = info(a);
    const GeomInfo& ib = info(b);
    const Surface sa = ia.surface;
    const Surface sb = ib.surface;
    const bool object_on_scene =
        (sa == Surface::object && is_scene(sb)) || (sb == Surface::object && is_scene(sa));
    for (int i = 0; i < n; ++i) {
      dContact contact{};
      contact.geom = contact_geoms[static_cast<std::size_t>(i)];
      contact.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
      contact.surface.mu = std::min(mu_of(sa), mu_of(sb));
      contact.surface.soft_erp = contact_erp;
      contact.surface.soft_cfm = contact_cfm;
      if (object_on_scene && rolling_m > 0.0) {
        contact.surface.mode |= dContactRolling;
        contact.surface.rho = rolling_m;
        contact.surface.rho2 = rolling_m;
        contact.surface.rhoN = 0.0;
      }
      const dJointID joint = dJointCreateContact(world, contact_group, &contact);
      dJointAttach(joint, dGeomGetBody(a), dGeomGetBody(b));
    }
    if (is_collision(ia, ib)) {
      // The robot part first, then what it met (for two robot parts, the lower part index).
      const bool a_first = ia.part >= 0 && (ib.part < 0 || ia.part < ib.part);
      const GeomInfo& part = a_first ? ia : ib;
      const GeomInfo& other = a_first ? ib : ia;
      double depth = 0.0;
      std::size_t deepest = 0;
      for (int i = 0; i < n; ++i) {
        const double d = contact_geoms[static_cast<std::size_t>(i)].depth;
        if (d > depth) {
          depth = d;
          deepest = static_cast<std::size_t>(i);
        }
      }
      if (!collided) {
        collision_part = part.name;
        collision_other = other.name;
        collision_depth_m = 0.0;
        collision_position = to_eigen(contact_geoms[deepest].pos);
      }
      if (!collided || (collision_part == part.name && collision_other == other.name)) {
        collision_depth_m = std::max(collision_depth_m, depth);
      }
      collided = true;
      colliding = true;
      collision_contacts += n;
    }
    for (const Surface s : {sa, sb}) {
      if (s == Surface::finger_right) {
        finger_contacts_step[0] += n;
      } else if (s == Surface::finger_left) {
        finger_contacts_step[1] += n;
      }
    }
  }

  static void near_pair(void* data, dGeomID a, dGeomID b) noexcept {
    static_cast<World*>(data)->add_contacts(a, b);
  }

  // Pairs within the robot: only the checked self pairs (adjacent links always overlap).
  static void near_self(void* data, dGeomID a, dGeomID b) noexcept {
    World& w = *static_cast<World*>(data);
    const int pa = info(a).part;
    const int pb = info(b).part;
    if (pa >= 0 && pb >= 0 &&
        w.self_checked[static_cast<std::size_t>(pa)][static_cast<std::size_t>(pb)]) {
      w.add_contacts(a, b);
    }
  }

  void collide() noexcept {
    finger_contacts_step = {0, 0};
    was_colliding = colliding;
    colliding = false;
    // The spaces cull by bounding boxes and category bits (base_link never meets the scene).
    const auto robot = reinterpret_cast<dGeomID>(robot_space);
    const auto scene = reinterpret_cast<dGeomID>(static_space);
    dSpaceCollide2(robot, scene, this, &near_pair);
    dSpaceCollide(robot_space, this, &near_self);
    if (object_present) {
      // A sleeping cylinder needs no support contacts; only the gripper can wake it.
      if (dBodyIsEnabled(object) != 0) {
        dSpaceCollide2(object_geom, scene, this, &near_pair);
      }
      dSpaceCollide2(object_geom, robot, this, &near_pair);
    }
    if (colliding && !was_colliding) {
      ++collision_events;
    }
  }
};

SimBackend::SimBackend(const config::RobotConfig& robot, const config::SceneConfig& scene,
                       SimOptions options)
    : robot_(robot), scene_(scene), options_(std::move(options)) {
  stats_.max_abs_torque_nm.setZero();
  stats_.torque_limit_nm.setZero();
}

SimBackend::~SimBackend() = default;

hal::Status SimBackend::configure() {
  init_ode_once();
  world_ = std::make_unique<World>();
  World& w = *world_;
  const auto& physics = scene_.physics;
  w.step_s = physics.step_s;
  w.contact_erp = physics.contact_erp;
  w.contact_cfm = physics.contact_cfm;
  w.object_mu = scene_.target.friction;
  w.shelf_mu = scene_.shelf.friction;
  w.bin_mu = scene_.bin.friction;
  w.finger_mu = robot_.gripper.friction_mu;
  w.obstacle_mu = scene_.shelf.friction;
  w.rolling_m = physics.rolling_friction_m;

  // QuickStep shuffles constraints with ODE's global generator: seed it for repeatable runs.
  dRandSetSeed(1);
  w.world = dWorldCreate();
  dWorldSetGravity(w.world, 0, 0, -kGravity);
  dWorldSetQuickStepNumIterations(w.world, physics.solver_iterations);
  dWorldSetContactMaxCorrectingVel(w.world, physics.max_correcting_velocity_m_s);
  dWorldSetContactSurfaceLayer(w.world, 0.0005);
  dWorldSetERP(w.world, 0.2);
  dWorldSetCFM(w.world, 1e-9);
  w.static_space = dSimpleSpaceCreate(nullptr);
  w.robot_space = dSimpleSpaceCreate(nullptr);
  dSpaceSetCleanup(w.robot_space, 1);
  w.contact_group = dJointGroupCreate(0);

  // Every geom's GeomInfo lives in geom_info: reserve it all now, the geoms keep pointers.
  const std::vector<config::SceneShape> scene_shapes = config::scene_shapes(scene_);
  w.geom_info.reserve(scene_shapes.size() + config::kRobotParts + 1);
  w.scene_names.reserve(scene_shapes.size());
  auto tag = [&w](dGeomID geom, Surface surface, int part, const char* name, unsigned long category,
                  unsigned long collide_with) {
    w.geom_info.push_back({surface, part, name});
    dGeomSetData(geom, &w.geom_info.back());
    dGeomSetCategoryBits(geom, category);
    dGeomSetCollideBits(geom, collide_with);
  };

  // Static scene: the collision model's floor, shelf, bin and obstacles.
  for (const config::SceneShape& shape : scene_shapes) {
    w.scene_names.push_back(shape.name);
    dGeomID geom = create_geom(w.static_space, shape.shape);
    if (shape.shape.kind != config::ShapeKind::half_space) {
      const Eigen::Vector3d& t = shape.shape.pose.translation();
      dGeomSetPosition(geom, t.x(), t.y(), t.z());
      set_geom_rotation(geom, shape.shape.pose.linear(), false);
    }
    Surface surface = Surface::shelf;
    switch (shape.surface) {
      case config::SceneSurface::floor:
        surface = Surface::ground;
        break;
      case config::SceneSurface::shelf:
        surface = Surface::shelf;
        break;
      case config::SceneSurface::bin:
        surface = Surface::bin;
        break;
      case config::SceneSurface::obstacle:
        surface = Surface::obstacle;
        break;
    }
    tag(geom, surface, -1, w.scene_names.back().c_str(), kCatScene, kCatMoving | kCatObject);
  }
  for (int a = 0; a < config::kRobotParts; ++a) {
    w.self_checked[static_cast<std::size_t>(a)].fill(false);
  }
  for (const config::PartPair& pair : robot_.collision.self_pairs) {
    const auto a = static_cast<std::size_t>(pair.a);
    const auto b = static_cast<std::size_t>(pair.b);
    w.self_checked[a][b] = true;
    w.self_checked[b][a] = true;
  }
  const std::array<config::Shape, config::kRobotParts> shapes = config::robot_shapes(robot_);
  constexpr unsigned long kMovingCollides = kCatScene | kCatBase | kCatMoving | kCatObject;
  {
    // base_link: static, in the robot's space; it meets the moving parts and the object only.
    const config::Shape& shape = shapes[0];
    dGeomID base = create_geom(w.robot_space, shape);
    const Eigen::Vector3d& t = shape.pose.translation();
    dGeomSetPosition(base, t.x(), t.y(), t.z());
    set_geom_rotation(base, shape.pose.linear(), false);
    tag(base, Surface::link, 0, config::part_name(0), kCatBase, kCatMoving | kCatObject);
    w.robot_geoms.push_back(base);
  }

  // Arm bodies at q = 0: every URDF origin has rpy = 0, so each link frame is a translation.
  const auto& joints = robot_.urdf_joints;
  const auto& links = robot_.links;
  std::array<Eigen::Vector3d, kArm> frame_origin{};
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < kArm; ++i) {
    p += joints[static_cast<std::size_t>(i)].origin_m;
    frame_origin[static_cast<std::size_t>(i)] = p;
  }
  const Eigen::Vector3d gripper_in_l6 = joints[6].origin_m;
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const auto& link = links[idx + 1];
    if (!(link.mass_kg > 0.0)) {
      return hal::Status::failure("sim: link '" + link.name + "' has no mass in the robot config");
    }
    // Inertias are about each part's own centre of mass: set them there, then move the part.
    dMass mass;
    dMassSetParameters(&mass, link.mass_kg, 0, 0, 0, link.inertia_diag_kg_m2.x(),
                       link.inertia_diag_kg_m2.y(), link.inertia_diag_kg_m2.z(), 0, 0, 0);
    dMassTranslate(&mass, link.com_m.x(), link.com_m.y(), link.com_m.z());
    if (i == kArm - 1) {  // link_6 carries gripper_link (fixed joint)
      const auto& g = links[7];
      dMass gm;
      dMassSetParameters(&gm, std::max(g.mass_kg, 1e-3), 0, 0, 0,
                         std::max(g.inertia_diag_kg_m2.x(), 1e-6),
                         std::max(g.inertia_diag_kg_m2.y(), 1e-6),
                         std::max(g.inertia_diag_kg_m2.z(), 1e-6), 0, 0, 0);
      const Eigen::Vector3d at = gripper_in_l6 + g.com_m;
      dMassTranslate(&gm, at.x(), at.y(), at.z());
      dMassAdd(&mass, &gm);
    }
    const Eigen::Vector3d com(mass.c[0], mass.c[1], mass.c[2]);
    dMassTranslate(&mass, -com.x(), -com.y(), -com.z());
    w.com_in_link[idx] = com;
    dBodyID body = dBodyCreate(w.world);
    dBodySetMass(body, &mass);
    set_body_pose(body, frame_origin[idx] + com, Eigen::Matrix3d::Identity());
    dBodySetAutoDisableFlag(body, 0);
    w.links[idx] = body;
  }
  const auto& limits = robot_.model.limits;
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    dJointID hinge = dJointCreateHinge(w.world, nullptr);
    dJointAttach(hinge, w.links[idx], i == 0 ? nullptr : w.links[idx - 1]);
    const Eigen::Vector3d& anchor = frame_origin[idx];
    dJointSetHingeAnchor(hinge, anchor.x(), anchor.y(), anchor.z());
    const Eigen::Vector3d axis = joints[idx].axis.normalized();
    dJointSetHingeAxis(hinge, axis.x(), axis.y(), axis.z());
    // ODE stops only work inside (-pi, pi); wider ranges are enforced by the drive's set-point
    // clamp (a drive's software limit).
    const double lo = limits.lower_rad[i];
    const double hi = limits.upper_rad[i];
    if (lo > -std::numbers::pi && hi < std::numbers::pi) {
      dJointSetHingeParam(hinge, dParamLoStop, lo);
      dJointSetHingeParam(hinge, dParamHiStop, hi);
    }
    w.torque_limit_nm[idx] = joints[idx].effort_limit * physics.effort_scale;
    stats_.torque_limit_nm[i] = w.torque_limit_nm[idx];
    dJointSetHingeParam(hinge, dParamFMax, w.torque_limit_nm[idx]);
    dJointSetHingeParam(hinge, dParamVel, 0.0);
    dJointSetFeedback(hinge, &w.hinge_feedback[idx]);
    w.hinges[idx] = hinge;
  }

  // Link geoms on their bodies (whose origin is the link's centre of mass, axes the link's).
  auto attach = [&](int part, dBodyID body, const config::Shape& shape,
                    const Eigen::Vector3d& frame_in_body, Surface surface) {
    dGeomID geom = create_geom(w.robot_space, shape);
    dGeomSetBody(geom, body);
    const Eigen::Vector3d offset = frame_in_body + shape.pose.translation();
    dGeomSetOffsetPosition(geom, offset.x(), offset.y(), offset.z());
    set_geom_rotation(geom, shape.pose.linear(), true);
    tag(geom, surface, part, config::part_name(part), kCatMoving, kMovingCollides);
    w.robot_geoms.push_back(geom);
  };
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    attach(i + 1, w.links[idx], shapes[idx + 1], -w.com_in_link[idx], Surface::link);
  }

  // Gripper geometry on link_6: the gripper_link box, then the two fingers on sliders.
  const auto& gripper = robot_.gripper;
  const Eigen::Vector3d gripper_origin = frame_origin[kArm - 1] + gripper_in_l6;
  const Eigen::Vector3d l6_com = w.com_in_link[kArm - 1];
  attach(static_cast<int>(config::RobotPart::gripper), w.links[kArm - 1],
         shapes[static_cast<std::size_t>(config::RobotPart::gripper)], gripper_in_l6 - l6_com,
         Surface::gripper);
  for (int f = 0; f < 2; ++f) {
    const Eigen::Vector3d origin =
        gripper_origin + (f == 0 ? gripper.right_finger_origin_m : gripper.left_finger_origin_m);
    // Positive finger q closes: the right finger (negative y) moves +y, the left one -y.
    const Eigen::Vector3d close_axis = (f == 0 ? 1.0 : -1.0) * Eigen::Vector3d::UnitY();
    dBodyID body = dBodyCreate(w.world);
    dMass mass;
    dMassSetBoxTotal(&mass, gripper.finger_mass_kg, gripper.finger_box_m.x(),
                     gripper.finger_box_m.y(), gripper.finger_box_m.z());
    dBodySetMass(body, &mass);
    set_body_pose(body, origin, Eigen::Matrix3d::Identity());
    dBodySetAutoDisableFlag(body, 0);
    dGeomID geom = dCreateBox(w.robot_space, gripper.finger_box_m.x(), gripper.finger_box_m.y(),
                              gripper.finger_box_m.z());
    dGeomSetBody(geom, body);
    const int part =
        static_cast<int>(f == 0 ? config::RobotPart::finger_right : config::RobotPart::finger_left);
    tag(geom, f == 0 ? Surface::finger_right : Surface::finger_left, part, config::part_name(part),
        kCatMoving, kMovingCollides);
    w.robot_geoms.push_back(geom);
    w.finger_geoms[static_cast<std::size_t>(f)] = geom;
    dJointID slider = dJointCreateSlider(w.world, nullptr);
    dJointAttach(slider, body, w.links[kArm - 1]);
    dJointSetSliderAxis(slider, close_axis.x(), close_axis.y(), close_axis.z());
    dJointSetSliderParam(slider, dParamLoStop, gripper.finger_lower_m);
    dJointSetSliderParam(slider, dParamHiStop, gripper.finger_upper_m);
    dJointSetSliderParam(slider, dParamFMax, 0.0);
    dJointSetFeedback(slider, &w.slider_feedback[static_cast<std::size_t>(f)]);
    w.fingers[static_cast<std::size_t>(f)] = body;
    w.sliders[static_cast<std::size_t>(f)] = slider;
  }

  // Now pose everything at the home joints with the gripper open: the joints measure angles and
  // slider positions relative to the q = 0 poses they were created in.
  const auto& home = scene_.task.home_joints_rad;
  const double finger_q = gripper.open_command_m;
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  p.setZero();
  Eigen::Matrix3d r6 = r;
  Eigen::Vector3d p6 = p;
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    p += r * joints[idx].origin_m;
    r = r * Eigen::AngleAxisd(home[i], joints[idx].axis.normalized()).toRotationMatrix();
    set_body_pose(w.links[idx], p + r * w.com_in_link[idx], r);
    w.q_rad[idx] = home[i];
    w.raw_rad[idx] = wrap_pi(home[i]);
    r6 = r;
    p6 = p;
  }
  for (int f = 0; f < 2; ++f) {
    const Eigen::Vector3d origin =
        gripper_in_l6 + (f == 0 ? gripper.right_finger_origin_m : gripper.left_finger_origin_m);
    const Eigen::Vector3d close_axis = (f == 0 ? 1.0 : -1.0) * Eigen::Vector3d::UnitY();
    set_body_pose(w.fingers[static_cast<std::size_t>(f)],
                  p6 + r6 * (origin + finger_q * close_axis), r6);
  }
  w.finger_target_m = finger_q;
  w.action = hal::GripperAction::open;

  // The cylinder, standing (axis along z).
  if (options_.object_position_m) {
    const auto& t = scene_.target;
    w.object = dBodyCreate(w.world);
    dMass mass;
    dMassSetCylinderTotal(&mass, t.mass_kg, 3, t.radius_m, t.length_m);
    dBodySetMass(w.object, &mass);
    set_body_pose(w.object, *options_.object_position_m, Eigen::Matrix3d::Identity());
    // At rest (on the shelf, in the bin) the cylinder leaves the solver: most of a run's
    // contact rows disappear. A contact with the moving gripper wakes it.
    dBodySetAutoDisableFlag(w.object, 1);
    dBodySetAutoDisableLinearThreshold(w.object, 0.005);
    dBodySetAutoDisableAngularThreshold(w.object, 0.02);
    dBodySetAutoDisableSteps(w.object, 20);
    dBodySetAutoDisableTime(w.object, 0);
    w.object_geom = dCreateCylinder(nullptr, t.radius_m, t.length_m);
    dGeomSetBody(w.object_geom, w.object);
    tag(w.object_geom, Surface::object, -1, "object", kCatObject,
        kCatScene | kCatBase | kCatMoving);
    w.object_present = true;
  }

  update_state();
  command_.position_rad = state_.position_rad;
  command_.velocity_ff_rad_s.setZero();
  gripper_command_.action = hal::GripperAction::hold;
  return hal::Status::success();
}

hal::Status SimBackend::activate() {
  if (!world_) {
    return hal::Status::failure("sim: activate before configure");
  }
  update_state();
  command_.position_rad = state_.position_rad;
  command_.velocity_ff_rad_s.setZero();
  world_->last_write = std::chrono::steady_clock::now();
  world_->carry_s = 0.0;
  return hal::Status::success();
}

hal::Status SimBackend::deactivate() {
  return hal::Status::success();
}

hal::Status SimBackend::shutdown() {
  world_.reset();
  return hal::Status::success();
}

void SimBackend::update_state() noexcept {
  World& w = *world_;
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    state_.position_rad[i] = w.q_rad[idx];
    state_.velocity_rad_s[i] = dJointGetHingeAngleRate(w.hinges[idx]);
    const dJointFeedback& fb = w.hinge_feedback[idx];
    dVector3 axis;
    dJointGetHingeAxis(w.hinges[idx], axis);
    state_.effort_nm[i] = fb.t1[0] * axis[0] + fb.t1[1] * axis[1] + fb.t1[2] * axis[2];
    state_.drive[idx] = hal::DriveStatus::enabled;
  }
  state_.effort_valid = true;
  const auto& gripper = robot_.gripper;
  const double q =
      0.5 * (dJointGetSliderPosition(w.sliders[0]) + dJointGetSliderPosition(w.sliders[1]));
  gripper_state_.opening_m = gripper.gap_at_zero_m - 2.0 * q;
  gripper_state_.force_n = w.grip_force_n;
  gripper_state_.done = w.done;
  gripper_state_.holding = w.holding;
  w.finger_contacts = w.finger_contacts_step;
  // Collisions of the steps since the last read, as a drive's collision detection reports them.
  collision_.active = w.collided;
  collision_.events = w.collision_events;
  if (w.collided) {
    copy_name(collision_.part, w.collision_part);
    copy_name(collision_.other, w.collision_other);
    collision_.depth_m = w.collision_depth_m;
    collision_.position_m = w.collision_position;
  }
  w.collided = false;
  stats_.collision_events = static_cast<std::int64_t>(w.collision_events);
  stats_.collision_contacts = w.collision_contacts;
}

void SimBackend::step_once() noexcept {
  World& w = *world_;
  const auto& limits = robot_.model.limits;
  const double gain = scene_.physics.position_gain_1_s;
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const double target =
        std::clamp(command_.position_rad[i], limits.lower_rad[i], limits.upper_rad[i]);
    double velocity = command_.velocity_ff_rad_s[i] + gain * (target - w.q_rad[idx]);
    // A drive never runs faster than its rated speed (with a little headroom to catch up).
    const double vmax = 1.2 * limits.velocity_rad_s[i];
    if (vmax > 0.0) {
      velocity = std::clamp(velocity, -vmax, vmax);
    }
    dJointSetHingeParam(w.hinges[idx], dParamVel, velocity);
  }

  // Gripper: the action selects the finger target; "hold" keeps the previous one.
  const auto& gripper = robot_.gripper;
  // A new open/close (a change of the commanded action) restarts the motion and clears done;
  // the same action sent again every cycle does not.
  const auto action = gripper_command_.action;
  if (action != hal::GripperAction::hold && action != w.last_command) {
    w.action = action;
    w.finger_target_m =
        action == hal::GripperAction::close ? gripper.close_command_m : gripper.open_command_m;
    w.stopped_time_s = 0.0;
    w.done = false;
    w.holding = false;
  }
  w.last_command = action;
  const double force_limit =
      std::max(0.0, std::min({gripper_command_.max_force_n, gripper.finger_effort_n,
                              options_.gripper_force_limit_n}));
  double force = 0.0;
  const std::array<double, 2> q{dJointGetSliderPosition(w.sliders[0]),
                                dJointGetSliderPosition(w.sliders[1])};
  const std::array<double, 2> rate{dJointGetSliderPositionRate(w.sliders[0]),
                                   dJointGetSliderPositionRate(w.sliders[1])};
  const double gap_rate = rate[0] + rate[1];
  const bool pressing = w.action == hal::GripperAction::close &&
                        (w.finger_contacts_step[0] > 0 || w.finger_contacts_step[1] > 0);
  if (pressing) {
    // On the object the drive switches from speed to force control (as an electric gripper
    // does at stall). The fingers are coupled like a rack-and-pinion mechanism: the right one
    // pushes with the force limit (lightly damped), the left one mirrors its position with a
    // stiff servo, so the grip stays centred and rigid sideways. Two velocity motors fighting
    // through a 50 g object would chatter in the iterative solver instead.
    dJointSetSliderParam(w.sliders[0], dParamFMax, 0.0);
    const double push = std::clamp(force_limit - 20.0 * rate[0], 0.0, force_limit);
    dJointAddSliderForce(w.sliders[0], push);
    force = push;
    dJointSetSliderParam(w.sliders[1], dParamVel, 50.0 * (q[0] - q[1]));
    dJointSetSliderParam(w.sliders[1], dParamFMax, kCouplingForceFactor * gripper.finger_effort_n);
  } else {
    for (std::size_t f = 0; f < 2; ++f) {
      // Proportional slow-down in the last few millimetres, full finger speed before; a little
      // centring keeps the coupled fingers symmetric.
      const double v = std::clamp(20.0 * (w.finger_target_m - q[f]), -gripper.finger_velocity_m_s,
                                  gripper.finger_velocity_m_s) +
                       10.0 * (q[1 - f] - q[f]);
      dJointSetSliderParam(w.sliders[f], dParamVel, v);
      dJointSetSliderParam(w.sliders[f], dParamFMax, force_limit);
      // The motor's force is part of the joint's constraint force along its axis.
      const dJointFeedback& fb = w.slider_feedback[f];
      dVector3 axis;
      dJointGetSliderAxis(w.sliders[f], axis);
      force += 0.5 * std::abs(fb.f1[0] * axis[0] + fb.f1[1] * axis[1] + fb.f1[2] * axis[2]);
    }
  }
  // The gripper judges "stopped" on the gap between the fingers, filtered over ~20 ms as a
  // position encoder would be: a squeezed object chatters in contact, the gap does not move.
  const double alpha = std::min(1.0, w.step_s / 0.02);
  w.gap_rate_m_s += alpha * (gap_rate - w.gap_rate_m_s);
  const bool stopped = std::abs(w.gap_rate_m_s) < scene_.physics.gripper_stop_velocity_m_s;
  w.grip_force_n = force;
  w.stopped_time_s = stopped ? w.stopped_time_s + w.step_s : 0.0;
  // Status as a gripper controller reports it: "holding" latches when the fingers stall on an
  // object short of the close position while pushing; it is lost only when the fingers close
  // on past the grasp gap (the object slipped out), not on contact chatter.
  const double gap = gripper.gap_at_zero_m - (q[0] + q[1]);
  if (w.holding) {
    if (gap < w.grasp_gap_m - scene_.physics.gripper_loss_gap_m) {
      w.holding = false;
      w.done = false;
      w.stopped_time_s = 0.0;
    }
  } else if (w.stopped_time_s >= scene_.physics.gripper_stop_time_s) {
    w.done = true;
    const double q_mean = 0.5 * (q[0] + q[1]);
    if (w.action == hal::GripperAction::close && force_limit > 0.0 &&
        q_mean < w.finger_target_m - 0.002 && w.grip_force_n >= 0.5 * force_limit) {
      w.holding = true;
      w.grasp_gap_m = gap;
    }
  } else if (w.stopped_time_s == 0.0 && !w.holding) {
    w.done = false;
  }

  w.collide();
  dWorldQuickStep(w.world, w.step_s);
  dJointGroupEmpty(w.contact_group);
  ++w.steps;
  ++stats_.steps;

  bool saturated = false;
  for (int i = 0; i < kArm; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const double raw = dJointGetHingeAngle(w.hinges[idx]);
    w.q_rad[idx] += wrap_pi(raw - w.raw_rad[idx]);
    w.raw_rad[idx] = raw;
    const dJointFeedback& fb = w.hinge_feedback[idx];
    dVector3 axis;
    dJointGetHingeAxis(w.hinges[idx], axis);
    const double torque = std::abs(fb.t1[0] * axis[0] + fb.t1[1] * axis[1] + fb.t1[2] * axis[2]);
    stats_.max_abs_torque_nm[i] = std::max(stats_.max_abs_torque_nm[i], torque);
    if (torque >= 0.999 * w.torque_limit_nm[idx]) {
      saturated = true;
    }
  }
  if (saturated) {
    ++stats_.saturated_steps;
  }
}

void SimBackend::step(int steps) noexcept {
  if (!world_) {
    return;
  }
  for (int i = 0; i < steps; ++i) {
    step_once();
  }
  update_state();
}

hal::ReturnType SimBackend::read(hal::Duration time, hal::Duration /*period*/) noexcept {
  if (!world_) {
    set_error("sim: read before configure");
    return hal::ReturnType::error;
  }
  update_state();
  state_.stamp = time;
  return hal::ReturnType::ok;
}

hal::ReturnType SimBackend::write(hal::Duration /*time*/, hal::Duration period) noexcept {
  if (!world_) {
    set_error("sim: write before configure");
    return hal::ReturnType::error;
  }
  for (int i = 0; i < kArm; ++i) {
    if (!std::isfinite(command_.position_rad[i]) || !std::isfinite(command_.velocity_ff_rad_s[i])) {
      set_error("sim: joint_%d command is not finite", i + 1);
      return hal::ReturnType::error;
    }
  }
  World& w = *world_;
  int steps = 0;
  if (options_.clock == ClockMode::stepped) {
    const double period_s = std::chrono::duration<double>(period).count();
    steps = std::max(1, static_cast<int>(std::lround(period_s / w.step_s)));
  } else {
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - w.last_write).count() + w.carry_s;
    w.last_write = now;
    steps = static_cast<int>(elapsed / w.step_s);
    w.carry_s = elapsed - steps * w.step_s;
    if (steps > scene_.physics.realtime_max_steps) {
      // Fell behind (a long stall): the world slows down rather than running a burst.
      steps = scene_.physics.realtime_max_steps;
      w.carry_s = 0.0;
    }
  }
  for (int i = 0; i < steps; ++i) {
    step_once();
  }
  return hal::ReturnType::ok;
}

bool SimBackend::object_pose(Eigen::Isometry3d& pose) const noexcept {
  if (!world_ || !world_->object_present) {
    return false;
  }
  const dReal* p = dBodyGetPosition(world_->object);
  const dReal* q = dBodyGetQuaternion(world_->object);  // w, x, y, z
  pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  pose.translation() = to_eigen(p);
  return true;
}

Eigen::Vector3d SimBackend::object_velocity() const noexcept {
  if (!world_ || !world_->object_present) {
    return Eigen::Vector3d::Zero();
  }
  return to_eigen(dBodyGetLinearVel(world_->object));
}

std::array<int, 2> SimBackend::finger_contacts() const noexcept {
  return world_ ? world_->finger_contacts_step : std::array<int, 2>{0, 0};
}

void SimBackend::remove_object() noexcept {
  if (!world_ || !world_->object_present) {
    return;
  }
  dGeomDisable(world_->object_geom);
  dBodyDisable(world_->object);
  world_->object_present = false;
}

void SimBackend::set_gripper_force_limit(double force_n) noexcept {
  options_.gripper_force_limit_n = std::max(0.0, force_n);
}

double SimBackend::sim_time_s() const noexcept {
  return world_ ? static_cast<double>(world_->steps) * world_->step_s : 0.0;
}

}  // namespace kr210::sim
