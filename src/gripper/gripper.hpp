// The parallel-jaw gripper model: finger and palm dimensions, their validation, and the
// limits an item must meet to be graspable (its smallest width within the opening).
#pragma once

#include "catalog/catalog.hpp"

#include <Eigen/Geometry>
#include <array>

namespace deepbin {

/// A box of the gripper's collision model, in the gripper frame.
struct GripperBox {
  Eigen::Vector3d center_m;  // box centre in the gripper frame
  Eigen::Vector3d size_m;    // full edge lengths along the gripper frame's axes
};

/// Gripper frame: origin midway between the fingertips, x the closing axis (the fingers
/// move along +-x), z the approach axis pointing up, away from the item (the gripper
/// descends along -z), y along the finger width. The palm sits above the fingers.
struct ParallelJawGripper {
  double max_opening_m = 0.05;       // largest distance between the finger pads
  double finger_width_m = 0.012;     // along y
  /// Along z: how far the fingers reach below the palm (palm underside to fingertip). Not
  /// the pad: the "finger ~12 x 22 mm" is the contact pad (finger_width_m x the lower
  /// 22 mm), and a real parallel-jaw finger reaches further below its housing - Franka Hand:
  /// finger joints 58.4 mm and the TCP (pad centre) 103.4 mm below the hand frame, i.e.
  /// ~45 mm of finger below the hand body (franka_description URDF). 22 mm made the 70 mm
  /// palm sweep into the pile for every grasp deeper than 17 mm below a neighbour's top
  /// (deepbin_bench planner, 30 piles: 1.03 -> 1.80 candidates per pile, piles without
  /// any 8 -> 2; 60 mm gives 1.93, so the gain flattens out beyond ~45 mm).
  double finger_length_m = 0.045;
  double finger_thickness_m = 0.006; // along x
  double palm_width_m = 0.070;       // along x; holds both fingers at full opening
  double palm_depth_m = 0.020;       // along y
  double palm_height_m = 0.015;      // along z
  /// The wrist/arm stub above the palm: a cylinder along the approach axis (z), centred on
  /// it, from the palm's top up. What makes a tilted approach honest: the flange and arm
  /// behind a real gripper cannot pass through the crate rim. 0 length: no stub (the
  /// top-down check of before tilted approaches). 40 mm x 15 cm: about a Franka Hand's
  /// flange and the last link behind it.
  double wrist_diameter_m = 0.040;
  double wrist_length_m = 0.150;

  /// Throws std::invalid_argument naming the field and value when a dimension is not
  /// positive and finite, or the palm is too narrow to carry the fully open fingers.
  void validate() const;

  /// Limits for rejectItemsThatDoNotFit: the item's smallest width must not exceed the
  /// maximum opening; the crate's inner size is passed through.
  ItemFitLimits fitLimits(double crate_inner_size_m = 0.15) const;

  /// Collision boxes at a given opening (0..max_opening_m): finger at -x, finger at +x,
  /// palm. Fingertips at z = 0, the palm's underside at z = finger_length_m.
  std::array<GripperBox, 3> collisionBoxes(double opening_m) const;
  /// The same for a gripper its caller has validated (and not changed since): no validate()
  /// per call, the opening still checked. For the planner's checker, which asks per pose.
  std::array<GripperBox, 3> collisionBoxesOfValid(double opening_m) const;
  /// The wrist stub's centre in the gripper frame (on the z axis, above the palm); its axis
  /// is z, its radius wrist_diameter_m / 2 and its length wrist_length_m.
  Eigen::Vector3d wristCenter() const;
  bool hasWrist() const { return wrist_length_m > 0.0; }
};

}  // namespace deepbin
