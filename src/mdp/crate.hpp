// The crate's plain dimensions (no physics) and the workspace they define: shared by the
// simulator, the planner's collision model, the message validation and the renderer, so
// those that only need its size do not depend on the simulator.
#pragma once

#include <Eigen/Geometry>

namespace deepbin {

/// Largest crate the simulator accepts ([sim.crate]; SimConfig::validate).
inline constexpr double kMaxCrateInnerSize_m = 2.0;
inline constexpr double kMaxCrateWall_m = 0.05;

/// A cubic open-top crate; its frame's origin is the centre of the inner floor, z up.
struct CrateConfig {
  double inner_size_m = 0.15;   // cubic: inner width, depth and height
  double wall_m = 0.002;
};

/// The region anything of an episode can be in, in the crate frame: the crate's outer box
/// grown by one inner size on each side and below, up to four inner sizes above the floor.
/// Default crate (0.15 m, 2 mm walls): |x|, |y| <= 0.227 m, -0.152 <= z <= 0.60 m. Every
/// position a message carries must lie in it (transport::ValidationLimits), and the
/// simulator keeps nothing outside it (an item outside is out of the crate: SimConfig's
/// gone_z_min_m / gone_z_max_m must lie within it).
inline Eigen::AlignedBox3d crateWorkspace(const CrateConfig& crate) {
  const double half = crate.inner_size_m / 2 + crate.wall_m + crate.inner_size_m;
  return Eigen::AlignedBox3d(Eigen::Vector3d(-half, -half, -(crate.wall_m + crate.inner_size_m)),
                             Eigen::Vector3d(half, half, 4.0 * crate.inner_size_m));
}

/// The workspace of the largest crate accepted: what a message checked without knowing the
/// crate (transport's default limits) must still lie in.
inline Eigen::AlignedBox3d largestCrateWorkspace() {
  return crateWorkspace(CrateConfig{kMaxCrateInnerSize_m, kMaxCrateWall_m});
}

}  // namespace deepbin
