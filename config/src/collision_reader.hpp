#pragma once
// Readers of the collision model's YAML sections, shared by the robot and scene loaders
// (config/src only; not public API).
#include "kr210/config/collision_model.hpp"
#include "kr210/config/yaml_reader.hpp"

#include <vector>

namespace kr210::config {

struct ObstacleConfig;

/// kr210.yaml `collision`.
RobotCollisionConfig read_robot_collision(const YamlNode& node);
/// scene.yaml `obstacles` (a sequence, may be empty).
std::vector<ObstacleConfig> read_obstacles(const YamlNode& node);

}  // namespace kr210::config
