// The crate's plain dimensions (no physics): shared by the simulator, the planner's collision
// model and the renderer, so those that only need its size do not depend on the simulator.
#pragma once

namespace deepbin {

/// A cubic open-top crate; its frame's origin is the centre of the inner floor, z up.
struct CrateConfig {
  double inner_size_m = 0.15;   // cubic: inner width, depth and height
  double wall_m = 0.002;
};

}  // namespace deepbin
