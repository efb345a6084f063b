// FCL collision check of a parallel-jaw grasp in a pile: the open gripper (fingers, palm and
// wrist stub) swept along its approach axis, top-down or tilted, from above the crate rim
// (and the pile) to the grasp, then the closing jaws; and of a push: the closed gripper
// lowered to the start beside an item, then its path along the push against the crate.
#pragma once

#include "catalog/catalog.hpp"
#include "gripper/gripper.hpp"
#include "mdp/crate.hpp"
#include "mdp/pile_types.hpp"
#include "planner/grasp_pose.hpp"

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

namespace fcl {
template <typename S> class CollisionObject;
using CollisionObjectd = CollisionObject<double>;
}  // namespace fcl

namespace deepbin {

/// Which collision check the planner runs. Sweep: GripperCollisionChecker (below), the real
/// check. SeedCode: SeedCodeChecker (planner/seed_code_check.hpp), the seed's public code's
/// check with its bugs, for comparing with the paper's numbers on their own terms only.
enum class CheckMode { Sweep, SeedCode };
const char* toString(CheckMode mode);  // "sweep", "seed_code"
/// Throws std::invalid_argument naming the text and the accepted values.
CheckMode parseCheckMode(const std::string& text);

/// Geometry of the collision check (model, not state).
struct GripperCheckConfig {
  /// The check the planner runs (see CheckMode). In seed_code mode only
  /// fingertip_below_center_m of the fields below applies.
  CheckMode mode = CheckMode::Sweep;
  /// How far the fingertips go below the grasp centre [m]: the contacts sit this far above
  /// the tips on the finger pads.
  double fingertip_below_center_m = 0.005;
  /// The sweep starts with the fingertips this far above max(crate rim, top of the pile) [m].
  double approach_clearance_m = 0.01;
  /// How far above the grasp the approach sweep starts at most [m]: the fingertips come down
  /// from min(the full sweep's top, grasp fingertips + this). Infinity (default): the full
  /// sweep from above the rim / pile top - a real gripper has to come down from outside the
  /// crate. A finite value models Dex-Net 2.0's GraspCollisionChecker.collides_along_approach,
  /// which backs the gripper up only `approach_dist` along the approach axis (0.10 m in
  /// Dex-Net's GQ-CNN dataset config): items higher than that above the grasp are ignored.
  double approach_distance_m = std::numeric_limits<double>::infinity();
  /// Pre-grasp opening: the fingers come down opened to the grasp's closing width plus this
  /// clearance on each side [m] (never wider than max_opening_m), then close. A servo or
  /// position-controlled parallel jaw (YuMi smart gripper, Franka Hand, Robotiq 2F) is
  /// commanded to any pre-grasp width; always descending fully open (Dex-Net's fixed open
  /// mesh) swept fingers through neighbours a 3 cm item does not need to touch. 10 mm per
  /// side leaves room for the pose error of a real system. Measured (30 piles, 45 mm
  /// fingers): 1.80 -> 2.00 candidates per pile; 1.0 restores the always-fully-open check.
  double pregrasp_clearance_m = 0.010;
  /// When the pre-shaped opening is blocked, check the fully open gripper too (a grasp is
  /// free when either opening is). false: the pre-shaped opening only.
  bool retry_fully_open = true;
  /// Check the gripper against the crate (floor and walls). false models the seed's setup,
  /// whose Dex-Net collision checker was given the items only: a grasp beside a wall counts
  /// as free (the real gripper would hit the wall). For reproducing the paper, not for use.
  bool check_crate = true;

  /// Throws std::invalid_argument naming the field and value when out of range.
  void validate() const;
};

/// Which part of the check failed first (Free when none did).
enum class GraspBlock { Free, TooWide, ApproachHitsOther, ApproachHitsWall, ApproachHitsTarget, ClosingHitsOther,
                        ClosingHitsWall, WristHitsOther, WristHitsWall, PushPathHitsWall };
const char* toString(GraspBlock block);

/// The stages of a grasp check as gripper-frame volumes, for tests and rendering: the open
/// gripper's sweep along its approach axis (finger, finger, palm) at the pre-grasp opening,
/// the wrist stub's sweep (a cylinder along z; length 0 when the gripper has none), the
/// closing sweep of each finger (finger at -x, finger at +x) from there to the contact width.
struct GripperSweepBoxes {
  std::array<Eigen::Vector3d, 3> approach_center_m, approach_size_m;  // in the gripper frame's axes
  std::array<Eigen::Vector3d, 2> closing_center_m, closing_size_m;
  Eigen::Vector3d wrist_center_m = Eigen::Vector3d::Zero();
  double wrist_radius_m = 0.0, wrist_length_m = 0.0;
  Eigen::Isometry3d gripper_to_crate = Eigen::Isometry3d::Identity();  // fingertip centre and orientation
};

/// Volumes (in the gripper frame, plus the gripper's pose in the crate frame) of a grasp
/// approached along its gripper z axis from where the gripper's lowest point is at
/// `sweep_top_tip_z_m` (top-down: the fingertips) to the grasp, the fingers opened to
/// `approach_opening_m` (negative: GripperCollisionChecker::pregraspOpening). Throws
/// std::invalid_argument when the sweep top is below that point or the approach axis does
/// not point up.
GripperSweepBoxes gripperSweepBoxes(const ParallelJawGripper& gripper, const GripperCheckConfig& config,
                                    const PlacedGrasp& grasp, double sweep_top_tip_z_m,
                                    double approach_opening_m = -1.0);

/// A push of the closed gripper, checked by GripperCollisionChecker::checkPush.
struct PushPose {
  Eigen::Vector3d tip_start_m = Eigen::Vector3d::Zero();  // fingertip centre at the start
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();   // horizontal unit vector
  double length_m = 0.05;
  /// false: the jaw axis (and the 70 mm palm) across the push, the fingers side by side;
  /// true: along it, the palm's narrow side leading.
  bool jaws_along_push = false;
  /// World from gripper frame: vertical approach; jaws across: x perpendicular to the push,
  /// y = -direction; jaws along: x = direction, y perpendicular.
  Eigen::Matrix3d rotation() const;
  /// The push direction in the gripper frame (-y across, +x along).
  Eigen::Vector3d directionInGripper() const;
};

/// Collision world of one pile. Builds one OBB BVH per catalog item (the triangulated
/// hulls of all its parts, item frame) once; setState() places the items and rebuilds the
/// broadphase (dynamic AABB tree of the items; the 5 crate slabs are tested before it). Not thread-safe: give
/// each thread its own checker.
class GripperCollisionChecker {
 public:
  /// `catalog` is read only during construction. Throws std::invalid_argument for a bad
  /// gripper, crate or config, or an item without geometry (naming the item).
  GripperCollisionChecker(const Catalog& catalog, const ParallelJawGripper& gripper, const CrateConfig& crate,
                          const GripperCheckConfig& config = {});
  ~GripperCollisionChecker();
  GripperCollisionChecker(const GripperCollisionChecker&) = delete;
  GripperCollisionChecker& operator=(const GripperCollisionChecker&) = delete;

  /// Places the pile. Throws std::invalid_argument for an item id outside the catalog, a
  /// non-finite pose, a position outside the crate's workspace (mdp/crate.hpp) or a
  /// non-finite bounding box (naming the slot, id and value): FCL sees only bounded boxes.
  void setState(const PileState& state);

  /// Checks the grasp on the item in `target_slot` of the current state: TooWide when the
  /// closing width exceeds the opening; the open gripper sweep against the other items, the
  /// crate slabs (floor and walls) and the target itself; the closing fingers against the
  /// other items and the crate slabs. At the pre-shaped opening, then (retry_fully_open)
  /// fully open; the block reported is the pre-shaped one's.
  GraspBlock check(std::size_t target_slot, const PlacedGrasp& grasp);
  /// The opening of the fingers during the approach for a grasp of `closing_width_m` [m].
  static double pregraspOpening(const ParallelJawGripper& gripper, const GripperCheckConfig& config,
                                double closing_width_m);
  bool isFree(std::size_t target_slot, const PlacedGrasp& grasp) { return check(target_slot, grasp) == GraspBlock::Free; }
  /// Checks a push: the closed gripper (fingers, palm, wrist) lowered straight down from
  /// above the rim / pile top to the start must touch nothing, the target included
  /// (Approach... / Wrist... blocks); its path along the push must not reach the crate walls
  /// (PushPathHitsWall). What it meets on the path is the point of the push.
  GraspBlock checkPush(const PushPose& push);

  /// Fingertip height at the top of the full sweep in the current state [m] (a finite
  /// approach_distance_m starts lower: min(this, grasp fingertips + approach_distance_m)).
  double sweepTopTipZ() const;
  std::uint64_t graspChecks() const { return grasp_checks_; }       // calls of check()
  std::uint64_t narrowphaseQueries() const { return narrowphase_queries_; }  // fcl::collide calls
  const ParallelJawGripper& gripper() const { return gripper_; }
  const CrateConfig& crate() const { return crate_; }

 private:
  struct Impl;
  struct Part;  // a placed gripper part (gripper_collision.cpp)
  GraspBlock checkAtOpening(std::size_t target_slot, const PlacedGrasp& grasp, const GripperSweepBoxes& sweep);
  /// Places gripper box `b` (0..4) or the wrist cylinder at `center` in the gripper frame.
  Part placeBox(std::size_t b, const Eigen::Isometry3d& gripper_to_crate, const Eigen::Vector3d& center,
                const Eigen::Vector3d& size);
  Part placeWrist(const Eigen::Isometry3d& gripper_to_crate, const Eigen::Vector3d& center, double radius, double length);
  /// True when the part collides with a crate slab (never without check_crate).
  bool hitsCrate(const Part& part);
  /// The crate, then the first pile item (other than `ignored_tag`) the part collides
  /// with: Free, or the `wall` / `other` block.
  GraspBlock againstPile(const Part& part, std::intptr_t ignored_tag, GraspBlock other, GraspBlock wall);

  std::unique_ptr<Impl> impl_;
  ParallelJawGripper gripper_;
  CrateConfig crate_;
  GripperCheckConfig config_;
  std::uint64_t grasp_checks_ = 0;
  std::uint64_t narrowphase_queries_ = 0;
};

}  // namespace deepbin
