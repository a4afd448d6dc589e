#pragma once
/// Where the default configuration files (kr210.yaml, scene.yaml, controller.yaml, can.yaml) are.

#include <string>

namespace kr210::config {

/// The folder of the default configuration files: $KR210_CONFIG_DIR if set, else the first
/// ANCESTOR/share/kr210/config holding kr210.yaml, ANCESTOR being the running executable's folder
/// and its parents (an installed PREFIX/bin/tool finds PREFIX/share/kr210/config; the build tree
/// carries BUILD/share/kr210/config, a link to the source tree's config/). When none has it, the
/// path an installed tree would use (so a "cannot open" error names it). Reads the file system.
[[nodiscard]] std::string default_config_dir();

}  // namespace kr210::config
