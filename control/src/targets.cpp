// Random pick-and-place targets over the shelf's graspable region (campaigns, tests, benchmarks).
#include "kr210/control/pick_place.hpp"

#include <random>

namespace kr210::control {

std::vector<Eigen::Vector3d> random_shelf_targets(const config::SceneConfig& scene, int count,
                                                  std::uint32_t seed, const TargetRegion& region) {
  const std::vector<config::ShelfBay> bays = config::shelf_bays(scene.shelf);
  std::vector<Eigen::Vector3d> targets;
  if (bays.empty() || count <= 0) {
    return targets;
  }
  std::mt19937 rng(seed);
  // [0, 1) from one raw draw: std::uniform_*_distribution differ between standard libraries.
  auto unit = [&rng] { return static_cast<double>(rng()) / 4294967296.0; };
  targets.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const auto bay_index = std::min(
        bays.size() - 1, static_cast<std::size_t>(unit() * static_cast<double>(bays.size())));
    const config::ShelfBay& bay = bays[bay_index];
    const double x = region.x_min_m + unit() * (region.x_max_m - region.x_min_m);
    const double centre = 0.5 * (bay.y_min_m + bay.y_max_m);
    const double y = centre + (2.0 * unit() - 1.0) * region.max_off_centre_m;
    // Standing on the board, 1 mm above it so it settles without a jolt.
    const double z = bay.floor_z_m + 0.5 * scene.target.length_m + 0.001;
    targets.emplace_back(x, y, z);
  }
  return targets;
}

}  // namespace kr210::control
