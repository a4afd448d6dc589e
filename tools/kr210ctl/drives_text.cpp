// Text of a `drives` action result (see drives_text.hpp). Every key is read with a default, as
// the four actions put different keys in their node objects: disable has no position or STO,
// reset-fault has state_before and error_code, a node that did not answer has only its state.
#include "drives_text.hpp"

#include <cstdio>
#include <string>

namespace kr210::cli {
namespace {

using nlohmann::json;

std::string drives_text_string(const json& object, const char* key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_string() ? it->get<std::string>() : std::string();
}

long long drives_text_integer(const json& object, const char* key, long long fallback) {
  const auto it = object.find(key);
  return it != object.end() && it->is_number_integer() ? it->get<long long>() : fallback;
}

bool drives_text_flag(const json& object, const char* key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_boolean() && it->get<bool>();
}

/// "node 3 (A3): " (a node id or joint that is missing reads as ?).
std::string drives_text_node_name(const json& n) {
  const long long node = drives_text_integer(n, "node", -1);
  const long long joint = drives_text_integer(n, "joint", -1);
  return "node " + (node < 0 ? std::string("?") : std::to_string(node)) + " (A" +
         (joint < 0 ? std::string("?") : std::to_string(joint)) + "): ";
}

/// "state, statusword 0x0237, position 1234 counts, STO active" with what the object has.
std::string drives_text_node_details(const json& n, const std::string& state) {
  std::string line = state.empty() ? std::string("state unknown") : state;
  if (const std::string sw = drives_text_string(n, "statusword"); !sw.empty()) {
    line += ", statusword " + sw;
  }
  if (n.contains("position_counts")) {
    line +=
        ", position " + std::to_string(drives_text_integer(n, "position_counts", 0)) + " counts";
  }
  if (drives_text_flag(n, "sto_active")) {
    line += ", STO active";
  }
  return line;
}

std::string drives_text_json_number(const json& value) {
  if (value.is_number_integer()) {
    return std::to_string(value.get<long long>());
  }
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value.is_number() ? value.get<double>() : 0.0);
  return buffer;
}

/// What the enable and home actions did, and the state every drive was left in.
std::string drives_text_ending(const json& result) {
  std::string text;
  const std::string action = drives_text_string(result, "action");
  if (action == "enable") {
    text += drives_text_flag(result, "enabled") ? "every drive was enabled" : "not enabled";
    if (const auto held = result.find("held_s"); held != result.end()) {
      text += ", held the position " + drives_text_json_number(*held) + " s";
    }
  }
  if (const auto homed = result.find("homed"); homed != result.end() && homed->is_array()) {
    if (homed->empty()) {
      text += "no joint was homed";
    }
    for (const json& h : *homed) {
      text += (text.empty() ? "" : "; ") + std::string("joint ") +
              std::to_string(drives_text_integer(h, "joint", 0)) + " homed by method " +
              std::to_string(drives_text_integer(h, "method", 0)) + ": position " +
              std::to_string(drives_text_integer(h, "position_before_counts", 0)) + " -> " +
              std::to_string(drives_text_integer(h, "position_after_counts", 0)) + " counts";
    }
  }
  if (drives_text_flag(result, "disabled")) {
    text += (text.empty() ? "" : "; ") + std::string("then disabled");
    if (const auto end = result.find("states_at_end");
        end != result.end() && end->is_array() && !end->empty()) {
      text += ", state at the end:";
      for (const json& s : *end) {
        text += " " + (s.is_string() ? s.get<std::string>() : std::string("?")) + ",";
      }
      text.pop_back();  // the last comma (the array has six entries)
    }
  }
  return text.empty() ? text : text + "\n";
}

}  // namespace

std::string drives_action_text(const json& result) {
  if (!result.is_object()) {
    return {};
  }
  std::string text;
  const std::string action = drives_text_string(result, "action");
  // enable and home take the nodes' states before they disable the drives: say so, as both end
  // with every drive disabled (the last line gives the state at the end).
  const char* when = action == "enable" || action == "home" ? "before disabling: " : "";
  if (const auto nodes = result.find("nodes"); nodes != result.end() && nodes->is_array()) {
    for (const json& n : *nodes) {
      if (!n.is_object()) {
        continue;
      }
      std::string state = drives_text_string(n, "state");
      if (const std::string before = drives_text_string(n, "state_before"); !before.empty()) {
        state = before + " -> " + state;
      }
      std::string line = drives_text_node_name(n) + when + drives_text_node_details(n, state);
      if (const std::string code = drives_text_string(n, "error_code"); !code.empty()) {
        line += ", error code " + code;
      }
      text += line + "\n";
    }
  }
  return text + drives_text_ending(result);
}

}  // namespace kr210::cli
