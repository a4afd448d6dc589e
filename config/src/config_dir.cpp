// Where the default configuration files are: found at run time from the executable's location, so
// an installed tree (PREFIX/bin/kr210ctl -> PREFIX/share/kr210/config) and the build tree (which
// carries BUILD/share/kr210/config, a link to the source tree's config/) both work and no path is
// compiled in.
#include "kr210/config/paths.hpp"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace kr210::config {

namespace {

constexpr const char* kRelative = "share/kr210/config";
constexpr int kMaxLevels = 5;  // PREFIX/bin, BUILD/tests/<module>, BUILD/tools/drives, ...

}  // namespace

std::string default_config_dir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("KR210_CONFIG_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    fs::path dir = exe.parent_path();
    for (int level = 0; level < kMaxLevels && !dir.empty(); ++level) {
      const fs::path candidate = dir / kRelative;
      if (fs::exists(candidate / "kr210.yaml", ec)) {
        return candidate.string();
      }
      if (dir == dir.parent_path()) {
        break;
      }
      dir = dir.parent_path();
    }
    // Not found: name where an installed tree would have it, so the error says where to look.
    return (exe.parent_path().parent_path() / kRelative).string();
  }
  return kRelative;
}

}  // namespace kr210::config
