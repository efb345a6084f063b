// The seed's collision check as its public code runs it ([planner.check] mode = "seed_code";
// thisisjeffchen/deep_bin_picking env/action_finder.py with Dex-Net's GraspCollisionChecker,
// docs/seed_code.md §1). It REPRODUCES A BUG ON PURPOSE, so that our simulator can be
// compared with the paper's numbers on their own terms; it says nothing about whether a
// grasp is free in the real pile. Its fake world: every item at the inverse of its pose with
// the quaternion read in the wrong component order, every item checked so far moved to the
// origin and left there, no crate; the fully open gripper (fingers and palm, no wrist, no
// closing sweep) at the grasp in the target's frame, tested at 11 poses backed off along
// Dex-Net's approach axis, against every item, the target included.
#pragma once

#include "catalog/catalog.hpp"
#include "graspdb/grasp.hpp"
#include "gripper/gripper.hpp"
#include "mdp/pile_types.hpp"
#include "planner/grasp_pose.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

namespace deepbin {

/// Dex-Net's approach axis of a grasp with jaw axis `jaw_axis` (item frame): the grasp
/// frame's x of ParallelJawPtGrasp3D.unrotated_full_axis, normalize(a_y, -a_x, 0), or
/// (1, 0, 0) when the jaw axis is vertical. The gripper moves along +x onto the grasp.
/// Throws std::invalid_argument for a non-finite or zero axis.
Eigen::Vector3d seedApproachAxis(const Eigen::Vector3d& jaw_axis);

/// Where the seed's checker puts an item with the real pose `pose` (crate frame): the
/// inverse of (R', p), i.e. rotation R'^T and translation -R'^T p, with R' the rotation of
/// the quaternion (w, x, y, z) = (q_x, q_y, q_z, q_w) - pybullet's xyzw read as wxyz.
Eigen::Isometry3d seedFakeItemPose(const ItemPose& pose);

/// The gripper frame (gripper/gripper.hpp: x the jaw axis, z pointing away from the item)
/// in the item frame for `grasp`, backed off `backoff_m` along its approach axis: x = the
/// jaw axis, z = -seedApproachAxis, the fingertip centre `fingertip_below_center_m` beyond
/// the grasp centre along the approach, minus backoff_m times the approach axis.
Eigen::Isometry3d seedGripperInItem(const Grasp& grasp, double backoff_m, double fingertip_below_center_m);

/// The candidate's gripper pose for the simulator (which lifts the item straight up and
/// only reads item_id and p_grasp): the top-down form when the jaw axis is within
/// `max_axis_tilt_rad` of horizontal; else the grasp centre, theta from the world axis'
/// horizontal projection (0 for a vertical axis), the rotation about z by theta, opening =
/// the grasp width. Throws as toTopDownGrasp.
PlacedGrasp seedCodePlacedGrasp(const Grasp& grasp, const ItemPose& pose, double max_axis_tilt_rad);

struct SeedCodeCheckResult {
  bool free = true;
  int hit_slot = -1;       // first slot (in slot order) found in collision, -1 when free
  int backoff_index = -1;  // its pose: backed off backoff_index * kApproachStep_m, -1 when free
};

/// The fake collision world of one plan() call. Not thread-safe.
class SeedCodeChecker {
 public:
  /// Dex-Net's collides_along_approach(grasp, 1.0, 0.1): poses at 0, 0.1, ..., 1.0 m.
  static constexpr int kApproachPoses = 11;
  static constexpr double kApproachStep_m = 0.1;

  /// `catalog` is read only here. Throws std::invalid_argument for a bad gripper, a
  /// negative or non-finite fingertip offset, or an item without geometry.
  SeedCodeChecker(const Catalog& catalog, const ParallelJawGripper& gripper, double fingertip_below_center_m);
  ~SeedCodeChecker();
  SeedCodeChecker(const SeedCodeChecker&) = delete;
  SeedCodeChecker& operator=(const SeedCodeChecker&) = delete;

  /// A new fake world: every item at seedFakeItemPose, none at the origin. Throws
  /// std::invalid_argument for an item id outside the catalog or a non-finite pose.
  void setState(const PileState& state);
  /// Moves the target to the origin (identity pose) for good (the seed's
  /// set_graspable_object, never undone), then tests the open gripper at the 11 poses in
  /// order against every item and stops at the first collision.
  SeedCodeCheckResult check(std::size_t target_slot, const Grasp& grasp);
  bool isFree(std::size_t target_slot, const Grasp& grasp) { return check(target_slot, grasp).free; }

  /// Where the item of `slot` is in the fake world now.
  Eigen::Isometry3d placement(std::size_t slot) const;
  bool atOrigin(std::size_t slot) const;

  std::uint64_t graspChecks() const { return grasp_checks_; }            // calls of check()
  std::uint64_t narrowphaseQueries() const { return narrowphase_queries_; }  // fcl::collide calls

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ParallelJawGripper gripper_;
  double fingertip_below_center_m_;
  std::uint64_t grasp_checks_ = 0;
  std::uint64_t narrowphase_queries_ = 0;
};

}  // namespace deepbin
