// The "sim" backend: the ODE world of sim_backend/sim.hpp, built from the robot config and
// config/scene.yaml (or the command's scene_path), clocked stepped or realtime as the command runs.
// Options: target_xyz = "x,y,z" (cylinder centre [m]; default spawn location 1),
//          target_index = N (1-based spawn location), object = none (no cylinder),
//          gripper_force = N (cap on the grip force [N]; 0 makes every grasp fail).
#include "backend_registry.hpp"
#include "command.hpp"
#include "kr210/config/scene.hpp"
#include "kr210/sim_backend/sim.hpp"

#include <sstream>
#include <stdexcept>

namespace kr210::cli {
namespace {

Eigen::Vector3d parse_xyz(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector3d p;
  char comma = 0;
  if (!(in >> p.x() >> comma >> p.y() >> comma >> p.z()) || !p.allFinite()) {
    throw UsageError("sim: target_xyz needs three numbers 'x,y,z', got '" + text + "'");
  }
  return p;
}

const BackendRegistrar backend_sim_registrar("sim", [](const BackendContext& context) {
  if (context.robot == nullptr) {
    throw std::logic_error("sim: the backend needs the robot config");
  }
  const std::string path =
      context.scene_path.empty() ? config::default_scene_path() : context.scene_path;
  const config::SceneConfig scene = config::load_scene(path, *context.robot);
  sim::SimOptions options;
  options.clock =
      context.clock == ClockMode::stepped ? sim::ClockMode::stepped : sim::ClockMode::realtime;
  options.object_position_m = scene.target.spawn_locations_m.front();
  const auto& opts = context.options;
  if (const auto it = opts.find("target_index"); it != opts.end()) {
    const int index = std::stoi(it->second);
    if (index < 1 || index > static_cast<int>(scene.target.spawn_locations_m.size())) {
      throw UsageError("sim: target_index " + it->second + " outside 1.." +
                       std::to_string(scene.target.spawn_locations_m.size()));
    }
    options.object_position_m = scene.target.spawn_locations_m[static_cast<std::size_t>(index - 1)];
  }
  if (const auto it = opts.find("target_xyz"); it != opts.end()) {
    options.object_position_m = parse_xyz(it->second);
  }
  if (const auto it = opts.find("object"); it != opts.end() && it->second == "none") {
    options.object_position_m.reset();
  }
  if (const auto it = opts.find("gripper_force"); it != opts.end()) {
    options.gripper_force_limit_n = std::stod(it->second);
    if (!(options.gripper_force_limit_n >= 0.0)) {
      throw UsageError("sim: gripper_force must be >= 0, got " + it->second);
    }
  }
  return std::unique_ptr<hal::HardwareInterface>(
      std::make_unique<sim::SimBackend>(*context.robot, scene, options));
});

}  // namespace
}  // namespace kr210::cli
