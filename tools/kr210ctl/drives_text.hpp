#pragma once
/// The text form of a `kr210ctl drives enable|disable|reset-fault|home` result: the same JSON
/// object that --json prints, turned into lines for a person. A pure function of the JSON, so it
/// is tested on result fixtures without a bus (tests/cli/drives_text_test.cpp); a key an action
/// does not have is left out, never read. Command-line code: allocates, throws nothing for any
/// JSON object.

#include <nlohmann/json.hpp>

#include <string>

namespace kr210::cli {

/// The lines (each ending in '\n') for `result`, one per node and one for what happened and the
/// state the drives were left in. The error itself is not repeated (it goes to stderr once).
[[nodiscard]] std::string drives_action_text(const nlohmann::json& result);

}  // namespace kr210::cli
