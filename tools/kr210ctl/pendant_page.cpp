// The pendant's page folder and model (see pendant_page.hpp). The model's layout is the one
// cmd_view.cpp embeds for the replay, so that both pages draw the scene with
// tools/viewer/src/scene.js.
#include "pendant_page.hpp"

#include "kr210/config/collision_model.hpp"
#include "kr210/control/phase.hpp"

#include <cstdlib>
#include <system_error>

namespace kr210::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kRelative = "share/kr210/pendant";
constexpr int kMaxLevels = 5;  // PREFIX/bin, BUILD/tools, ...

bool has_page(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "index.html", ec);
}

nlohmann::json vec(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

}  // namespace

std::optional<fs::path> find_pendant_dir(const std::string& option) {
  if (!option.empty())
    return has_page(option) ? std::optional<fs::path>(option) : std::nullopt;
  if (const char* env = std::getenv("KR210_PENDANT_DIR"); env != nullptr && *env != '\0')
    return has_page(env) ? std::optional<fs::path>(env) : std::nullopt;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec)
    return std::nullopt;
  fs::path dir = exe.parent_path();
  for (int level = 0; level < kMaxLevels && !dir.empty(); ++level) {
    if (has_page(dir / kRelative))
      return dir / kRelative;
    if (dir == dir.parent_path())
      break;
    dir = dir.parent_path();
  }
  return std::nullopt;
}

std::string pendant_missing_hint() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  const std::string where =
      ec ? std::string(kRelative) : (exe.parent_path().parent_path() / kRelative).string();
  return "the pendant page is not built (no index.html in " + where +
         " or another share/kr210/pendant above the executable): run tools/viewer/build (needs "
         "node "
         "and npm), or pass --www DIR";
}

nlohmann::json pendant_model(const config::RobotConfig& robot, const config::SceneConfig& scene) {
  nlohmann::json joints = nlohmann::json::array();
  for (int k = 0; k < 6; ++k) {
    const auto& joint = robot.urdf_joints[static_cast<std::size_t>(k)];
    joints.push_back({{"name", joint.name},
                      {"origin", vec(joint.origin_m)},
                      {"axis", vec(joint.axis)},
                      {"lower", robot.model.limits.lower_rad[k]},
                      {"upper", robot.model.limits.upper_rad[k]}});
  }
  const auto& g = robot.gripper;
  nlohmann::json boxes = nlohmann::json::array();
  for (const auto& box : scene.shelf.boxes())
    boxes.push_back({{"center", vec(box.center_m)}, {"size", vec(box.size_m)}});
  const auto& bin = scene.bin;
  nlohmann::json obstacles = nlohmann::json::array();
  for (const auto& o : scene.obstacles) {
    const bool is_box = o.shape.kind == config::ShapeKind::box;
    const Eigen::Quaterniond r(o.shape.pose.rotation());
    nlohmann::json item = {{"name", o.name},
                           {"shape", is_box ? "box" : "cylinder"},
                           {"center", vec(o.shape.pose.translation())},
                           {"quat_xyzw", {r.x(), r.y(), r.z(), r.w()}}};
    if (is_box) {
      item["size"] = vec(o.shape.size_m);
    } else {
      item["radius"] = o.shape.radius_m;
      item["length"] = o.shape.length_m;
    }
    obstacles.push_back(item);
  }
  nlohmann::json phases = nlohmann::json::array();
  for (int p = 0; p < control::kPhaseCount; ++p)
    phases.push_back(control::phase_name(static_cast<control::Phase>(p)));
  return {
      {"api", 1},
      {"robot",
       {{"joints", joints},
        {"gripper_joint", {{"origin", vec(robot.urdf_joints[6].origin_m)}}},
        {"gripper",
         {{"base_box", vec(g.base_box_m)},
          {"finger_box", vec(g.finger_box_m)},
          {"right_finger_origin", vec(g.right_finger_origin_m)},
          {"left_finger_origin", vec(g.left_finger_origin_m)},
          {"gap_at_zero", g.gap_at_zero_m}}}}},
      {"scene",
       {{"shelf", {{"boxes", boxes}}},
        {"bin",
         {{"center",
           vec(Eigen::Vector3d(bin.center_xy_m.x(), bin.center_xy_m.y(), bin.bottom_z_m))},
          {"outer_radius", bin.outer_radius_m},
          {"inner_radius", bin.inner_radius_m},
          {"z_min", 0.0},
          {"height", bin.height_m},
          {"floor", bin.floor_thickness_m}}},
        {"cylinder", {{"radius", scene.target.radius_m}, {"length", scene.target.length_m}}},
        {"obstacles", obstacles}}},
      {"phases", phases},
  };
}

}  // namespace kr210::cli
