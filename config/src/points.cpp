// The points file: read through the strict YamlNode, written as YAML text of our own format.
#include "kr210/config/points.hpp"

#include "kr210/config/yaml_reader.hpp"
#include "kr210/kinematics/kinematics.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace kr210::config {
namespace {

constexpr double kMaxPointJointRad = 10.0;  // beyond any joint limit: a unit mistake
constexpr double kMaxPointOffsetM = 100.0;
constexpr double kMaxPointAngleRad = 7.0;

std::string number(double value) {
  // The shortest of 15, 16, 17 significant digits that reads back as the same double.
  char buffer[40];
  for (const int digits : {15, 16, 17}) {
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, value == 0.0 ? 0.0 : value);
    if (std::strtod(buffer, nullptr) == value) {
      break;
    }
  }
  return buffer;
}

template <typename Vector>
std::string list(const Vector& v) {
  std::string out = "[";
  for (int i = 0; i < static_cast<int>(v.size()); ++i) {
    out += (i == 0 ? "" : ", ") + number(v[i]);
  }
  return out + "]";
}

bool bad_name(const std::string& name) {
  return name.empty() || name.size() > 64 ||
         name.find_first_of(" \t\r\n\"'/\\:#{}[],&*!|>%@`") != std::string::npos;
}

constexpr std::string_view kPointsKeys[] = {"points"};

std::vector<TaughtPoint> read_points(const YamlNode& root) {
  root.expect_keys(kPointsKeys);
  std::vector<TaughtPoint> out;
  const YamlNode list_node = root["points"];
  if (list_node.is_null()) {
    return out;
  }
  const auto items = list_node.items();
  if (items.size() > kMaxPoints) {
    list_node.fail(std::to_string(items.size()) + " points",
                   "at most " + std::to_string(kMaxPoints));
  }
  for (const YamlNode& item : items) {
    item.expect_keys({"name", "joints_rad", "tool", "base", "xyz_m", "rpy_rad"});
    TaughtPoint p;
    const YamlNode name = item["name"];
    p.name = name.as_string();
    if (bad_name(p.name)) {
      name.fail("'" + p.name + "'", "a name of 1 to 64 characters without spaces or quotes");
    }
    for (const TaughtPoint& known : out) {
      if (known.name == p.name) {
        name.fail("'" + p.name + "' a second time", "unique point names");
      }
    }
    const auto q = item["joints_rad"].items(kinematics::kNumJoints);
    for (int i = 0; i < kinematics::kNumJoints; ++i) {
      p.joints_rad[i] =
          q[static_cast<std::size_t>(i)].as_double(-kMaxPointJointRad, kMaxPointJointRad);
    }
    p.tool = item["tool"].as_string();
    p.base = item["base"].as_string();
    const auto xyz = item["xyz_m"].items(3);
    const auto rpy = item["rpy_rad"].items(3);
    double a[3];
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<std::size_t>(i);
      p.pose.translation()[i] = xyz[k].as_double(-kMaxPointOffsetM, kMaxPointOffsetM);
      a[i] = rpy[k].as_double(-kMaxPointAngleRad, kMaxPointAngleRad);
    }
    p.pose.linear() = kinematics::rotation_from_rpy(a[0], a[1], a[2]);
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

void check_point_name(const std::string& name) {
  if (bad_name(name)) {
    throw std::invalid_argument("point name '" + name +
                                "': 1 to 64 characters, no spaces, quotes or YAML punctuation");
  }
}

std::vector<TaughtPoint> load_points(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return {};
  }
  return read_points(YamlNode::load_file(path, kPointsKeys));
}

std::vector<TaughtPoint> load_points_from_string(const std::string& text, const std::string& name) {
  return read_points(YamlNode::load_string(text, name, kPointsKeys));
}

std::string points_text(const std::vector<TaughtPoint>& points) {
  std::string out =
      "# kr210ctl taught points (docs/programming.md): joints [rad] and the TCP pose of `tool` in\n"
      "# `base` they give (xyz [m], URDF roll-pitch-yaw [rad]). Written by `kr210ctl points "
      "save`.\n"
      "points:\n";
  if (points.empty()) {
    return out + "  []\n";
  }
  for (const TaughtPoint& p : points) {
    check_point_name(p.name);
    check_point_name(p.tool);
    check_point_name(p.base);
    out += "  - name: " + p.name + "\n    joints_rad: " + list(p.joints_rad) +
           "\n    tool: " + p.tool + "\n    base: " + p.base +
           "\n    xyz_m: " + list(Eigen::Vector3d(p.pose.translation())) +
           "\n    rpy_rad: " + list(kinematics::rpy_from_rotation(p.pose.linear())) + "\n";
  }
  return out;
}

void save_points(const std::string& path, const std::vector<TaughtPoint>& points) {
  const std::string text = points_text(points);
  const std::string temporary = path + ".tmp";
  {
    std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
    file << text;
    file.close();
    if (!file) {
      throw std::runtime_error("cannot write " + temporary);
    }
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    throw std::runtime_error("cannot replace " + path + ": " + ec.message());
  }
}

}  // namespace kr210::config
