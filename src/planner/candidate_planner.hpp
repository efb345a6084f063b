// Collision-free candidates for a pile state: grasps (top-down or tilted) by the multi-pass
// search of seed §3.3.2 (heuristic) or an exhaustive search that measures what the heuristic
// misses, then pushes of the top items.
// Pipeline of plan(): place the pile -> order items by height -> first pass (top items fully,
// others at ranks 1/11/22) -> while too few: random rounds over the "unlikely" list -> pushes.
#pragma once

#include "catalog/catalog.hpp"
#include "graspdb/grasp.hpp"
#include "gripper/gripper.hpp"
#include "planner/grasp_pose.hpp"
#include "planner/gripper_collision.hpp"
#include "planner/seed_code_check.hpp"
#include "mdp/crate.hpp"
#include "mdp/pile_types.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

namespace deepbin {

struct PlannerConfig {
  /// A grasp is usable top-down when its world jaw axis is within this angle of horizontal.
  /// 15 deg: the jaws close horizontally, so the closing force leaves the grasp axis by up to
  /// this angle; with mu = 0.5 (friction cone half-angle 26.6 deg) a contact whose normal lies
  /// along the axis stays well inside its cone, leaving margin for the grasp's own normal offset.
  double max_axis_tilt_rad = 15.0 * 3.14159265358979323846 / 180.0;
  /// Tilted approaches: the approach axis may lie up to this far from straight down, turned
  /// about the jaw axis (grasp_pose.hpp, tiltedGrasps) [deg]; 0 = top-down only, the seed's
  /// action space. 30: measured (200 episodes, seed 11, pushes on) greedy_highest clears
  /// 0.59 / 0.65 / 0.67 / 0.67 of the bin at 0 / 15 / 30 / 45 deg; 45 adds nothing but checks.
  double max_approach_tilt_deg = 30.0;
  /// Tilts tried per grasp: k/levels of the maximum (k = 1 .. levels), to both sides. 1: two
  /// levels cost 25% more planner time for no measurable gain.
  int approach_tilt_levels = 1;
  /// Pushes: for the `push_items` highest items, the closed gripper from the item's wall side
  /// towards the crate centre, and from its nearest neighbour away from it, `push_length_m`.
  bool pushes = true;
  int push_items = 10;                   // all items of a 10-item pile
  int pushes_per_item = 2;               // at most this many free pushes per item
  int push_compass_directions = 8;       // then these directions (every 360/n deg), inward first
  double push_length_m = 0.05;
  double push_gap_m = 0.005;             // start this far from the item's extent along the push
  double push_height_fraction = 0.3;     // fingertips at this fraction of the item's height
  /// Guarded descent: when the closed gripper cannot come down to push_height_fraction (it
  /// meets a neighbour or the crate on the way), it stops where it first meets something, as
  /// a robot lowering onto a heightmap or until a force threshold does (Zeng et al.'s pushes
  /// start at the surface height), and pushes from there, provided its fingertips are then
  /// at most this fraction of the item's height above the item's bottom (else the push could
  /// pass over the item). Equal to push_height_fraction: pushes only at that height.
  /// 0.6: measured on seed 11 (300 episodes) greedy_highest clears 0.642 / 0.692 / 0.679 at
  /// 0.3 (off) / 0.6 / 0.9, greedy 0.646 / 0.709 / 0.691; 0.9 ends more episodes by streak.
  double push_max_height_fraction = 0.6;
  /// The guarded descent stops this far above the first contact (its resolution) [m].
  double push_descent_clearance_m = 0.002;
  /// Return after the first pass when at least this many candidates were found; else search
  /// the unlikely list. 5 = half of a 10-item pile: enough choice for the learner's max over
  /// candidates while keeping the random rounds short.
  int min_candidates = 5;
  int fully_searched_items = 2;          // top items (by height) searched over all their grasps
  /// 0-based: the 1st, 11th and 22nd best grasps. A rank beyond an item's grasps is skipped;
  /// in check.mode seed_code it wraps modulo the item's grasp count (the seed's
  /// (11 i) % len(grasps)), a repeated grasp checked again.
  std::vector<int> sampled_ranks = {0, 10, 21};
  int unlikely_rounds = 10;              // at most this many passes over the unlikely list
  std::uint64_t seed_salt = 0;           // mixed into the per-state seed (e.g. a worker id)
  /// check.mode seed_code: the seed's checker (planner/seed_code_check.hpp) and every grasp
  /// usable (no top-down filter); tilted approaches (max_approach_tilt_deg) are then not
  /// generated: the seed approaches along each grasp's own axis.
  GripperCheckConfig check;

  /// Throws std::invalid_argument naming the field and value when out of range.
  void validate() const;
  /// The most candidates plan() can return for a state of `items` items: one grasp per item
  /// and, with pushes, pushes_per_item for each of the push_items highest (what a learner's
  /// replay must hold per state).
  int maxCandidates(int items) const {
    return items + (pushes ? std::min(push_items, items) * pushes_per_item : 0);
  }
};

enum class SearchMode { Heuristic, Exhaustive };

/// One collision-free grasp of one item, or one push, ready to be executed.
struct Candidate {
  GraspAction action;        // kind Grasp (item_id, pose, opening, p_grasp) or Push
  int grasp_index = -1;      // index into the item's ItemGrasps::grasps (-1: a push)
  int slot = -1;             // index into PileState::items
  int search_pass = 0;       // 1: first pass, 2: unlikely rounds, 0: exhaustive, 3: push
};

struct PlanStats {
  std::uint64_t grasps_checked = 0;        // collision checks (full gripper sweep) run
  std::uint64_t narrowphase_queries = 0;   // FCL narrowphase calls inside those checks
  int unlikely_after_first_pass = 0;       // items on the unlikely list after the first pass
  int unlikely_rounds_run = 0;
  std::uint64_t pushes_checked = 0;        // push checks run
};

/// Plans candidates for pile states. Builds the collision model of every catalog item once;
/// not thread-safe (one planner per thread). The grasp database must have one entry per
/// catalog item, grasps sorted by decreasing p_grasp.
class CandidatePlanner {
 public:
  /// Copies what it needs. Throws std::invalid_argument when the database does not match the
  /// catalog's size, or for a bad config/gripper/crate.
  CandidatePlanner(const Catalog& catalog, const GraspDatabase& database, const ParallelJawGripper& gripper,
                   const CrateConfig& crate, const PlannerConfig& config = {});

  /// Candidates for `state`, at most one per item, in the order found (heuristic: the top
  /// two items first when they have one; exhaustive: items by decreasing height). The same
  /// state always gives the same candidates. Throws std::invalid_argument for an item id
  /// outside the catalog or a non-finite pose.
  std::vector<Candidate> plan(const PileState& state, SearchMode mode, PlanStats* stats = nullptr);

  /// Indices (into the item's grasp list, decreasing p_g) of the grasps usable for the item
  /// in `pose`, each with its gripper poses: the top-down one (when the jaw axis is nearly
  /// horizontal), then the tilted ones by increasing tilt; grouped by grasp. check.mode
  /// seed_code: every grasp, once, with seedCodePlacedGrasp's pose.
  std::vector<std::pair<int, PlacedGrasp>> usableGrasps(const ItemPose& pose) const;
  /// The pushes proposed for the item in `slot` of `state`, before their check, each with the
  /// jaws across the push, then along it: towards the crate centre, then away from the
  /// nearest neighbour (each when defined), then push_compass_directions more, the most
  /// inward first (none within 22.5 deg of one before).
  std::vector<PushPose> proposedPushes(const PileState& state, std::size_t slot) const;
  /// True when some grasp of the item in `pose` is collision-free with every other item gone:
  /// false means the crate alone blocks it there (e.g. flat against a wall, in a corner), which
  /// no order of removals can change and only a push could. Replaces the checker's state.
  bool graspableAlone(const ItemPose& pose);

  /// Slots of `state` ordered by decreasing centre-of-mass height (ties: lower slot first).
  static std::vector<std::size_t> slotsByHeight(const PileState& state);
  /// The seed of the random rounds for `state`: a hash of its ids and pose bits and the salt.
  static std::uint64_t stateSeed(const PileState& state, std::uint64_t salt);

  GripperCollisionChecker& checker() { return checker_; }
  /// The seed's checker in check.mode seed_code (its state: the last plan() call), else null.
  SeedCodeChecker* seedCodeChecker() { return seed_checker_.get(); }
  const PlannerConfig& config() const { return config_; }

 private:
  struct ItemSearch;  // one item's usable grasps and which were tried (candidate_planner.cpp)

  const ItemGrasps& graspsOf(int item_id) const;
  /// Per slot, highest first: the item's usable grasps, none tried.
  std::vector<ItemSearch> itemSearches(const PileState& state) const;
  /// Places and checks the poses of the item's usable grasp `k` in order; on the first free
  /// one appends its candidate (search_pass `pass`) and returns true.
  bool tryGrasp(const PileState& state, ItemSearch& item, std::size_t k, int pass, std::vector<Candidate>& candidates);
  /// The heuristic's first pass; returns the items it found nothing for.
  std::vector<ItemSearch*> firstPass(const PileState& state, std::vector<ItemSearch>& items,
                                     std::vector<Candidate>& candidates);
  /// The heuristic's random rounds over `unlikely` until min_candidates are found.
  void unlikelyRounds(const PileState& state, std::vector<ItemSearch*> unlikely, std::vector<Candidate>& candidates,
                      PlanStats& stats);
  /// True when usableGrasps lists poses of `grasp` for the item at `pose` (without placing them).
  bool hasPose(const Grasp& grasp, const ItemPose& pose) const;
  /// Appends the poses usableGrasps lists for `grasp` at `pose`, in its order.
  void appendPoses(const Grasp& grasp, const ItemPose& pose, std::vector<PlacedGrasp>& out) const;

  std::vector<Candidate> planPushes(const PileState& state, PlanStats& stats);
  /// Checks `push` at its start height and, when the gripper cannot get down there, by the
  /// guarded descent down to it from `highest_tip_z_m`; on success returns true with the
  /// push's tip at the height where it starts.
  bool checkPushWithDescent(PushPose& push, double highest_tip_z_m, PlanStats& stats);
  /// The item's world bounds from its hull vertices.
  Eigen::AlignedBox3d itemBounds(const ItemPose& pose) const;

  GraspDatabase database_;
  std::vector<std::vector<Eigen::Vector3d>> item_points_;  // hull vertices per catalog item, item frame
  PlannerConfig config_;
  GripperCollisionChecker checker_;
  std::unique_ptr<SeedCodeChecker> seed_checker_;  // check.mode seed_code only
  std::vector<PlacedGrasp> pose_scratch_;          // plan(): the poses of the grasp being tried
};

}  // namespace deepbin
