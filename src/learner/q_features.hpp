// State-action features of seed §3.6.1 (phi_simple, phi_complete) and ours (phi_stack for
// top-down grasps, phi_pile for tilted grasps and pushes) as a sparse state block shared by
// all candidates of one state plus a small dense action block per candidate.
#pragma once

#include "mdp/pile_types.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace deepbin {

/// What the learner needs of one candidate action (a grasp or a push; GraspAction's fields).
struct ActionFeatures {
  int item_id = -1;        // catalog index of the item the grasp removes (push: the item pushed)
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0, depth_m = 0.0;  // 4-DOF grasp centre / push start, crate frame
  double p_grasp = 0.0;    // success probability in [0, 1] (push: 0)
  bool push = false;       // a push (GraspAction::Kind::Push), else a grasp
  double tilt_rad = 0.0;   // grasp: angle between its approach and straight down (0 top-down)
  double opening_m = 0.0;  // grasp: jaw opening at the grasp
  double push_dx = 0.0, push_dy = 0.0;  // push: horizontal unit direction
  double push_length_m = 0.0;           // push: distance moved
};
ActionFeatures toActionFeatures(const GraspAction& action);
std::vector<ActionFeatures> toActionFeatures(const std::vector<GraspAction>& actions);

enum class FeatureKind { Simple, Complete, Stack, Pile, Local };
/// "simple" / "complete" / "stack" / "pile" / "local"; throws std::invalid_argument naming the value otherwise.
FeatureKind parseFeatureKind(const std::string& name);
const char* toString(FeatureKind kind);

/// Layout of a feature vector: [state block (state_dim) | action block (action_dim)].
///
/// Item slots: the items of the state sorted by decreasing centre-of-mass z (ties: smaller
/// item id, then earlier in PileState::items); slot k holds the k-th item; slots beyond the
/// item count are zero. A state with more than max_items items is rejected (throws).
///
/// Simple (seed §3.6.1, first list):
///   state block  slot k (k < max_items): catalog_size entries, z_i * e_i
///   action block [depth, p_grasp, z of the target item]                     (3)
///   state_dim = max_items * catalog_size; ≤ max_items non-zeros.
/// Complete (seed §3.6.1, second list):
///   state block  slot k: [one-hot item id (catalog_size), x, y, z, qw, qx, qy, qz]
///                (quaternion sign chosen with qw >= 0, since q and -q are one rotation)
///   action block [x, y, cos 2θ, sin 2θ, depth, p_grasp]                      (6)
///                (θ enters as the angle doubled: a parallel-jaw grasp at θ and θ + π is the
///                same grasp, and the encoding is continuous across ±π/2)
///   state_dim = max_items * (catalog_size + 7); ≤ 8 * max_items non-zeros.
/// Stack (ours, not the seed's): phi_simple plus how the target item lies in the pile, from the
/// poses alone (what decides whether lifting it drags others out):
///   state block  as Simple
///   action block [depth, p_grasp, z of the target, z_top - z_target,
///                 items above the target whose centre is within kStackRadiusM horizontally / 10,
///                 items whose centre is higher than the target's / 10]                  (6)
/// Pile (ours, for the default action space of tilted grasps and pushes): phi_stack's blocks
/// plus what tells a push from a grasp, how the gripper comes in, what the target rests on and,
/// for a push, where it sends the item and what stands in its way:
///   state block  as Simple
///   action block [push (1/0), depth, p_grasp, z of the target, z_top - z_target,
///                 above_near / 10, above / 10, below_near / 10 (items lower than the target
///                 within kStackRadiusM horizontally: what it may rest on),
///                 grasp: sin(approach tilt), opening; |x|, |y| of the target (how near a wall),
///                 push: direction . unit vector from the target to the crate centre,
///                       items ahead / 10 (centres in the corridor the push sweeps: ahead of
///                       the target by at most length + kPushReachM, within kPushHalfWidthM
///                       of its line), length]                                          (15)
///   (the grasp-only entries are 0 for a push, the push-only ones 0 for a grasp)
/// Local (ours): phi_pile's action block alone, with no state block: the pile enters only as it
///   bears on each candidate (heights, what rests on and under the target, the walls, the push's
///   corridor), not as item-id slots. state_dim = 0. With the catalog's 96 ids x 10 slots the
///   state block is 960 inputs a network must learn to ignore for ranking candidates; without it
///   the same training chose better (docs/results, session 11).
///
/// Every length (x, y, z, depth, z_top - z_target, opening, push length) enters in units of length_unit_m: the
/// same information whatever the unit, but a network's first layer learns from inputs of
/// order 1 far faster than from centimetre differences written in metres (with Adam a
/// weight moves about one learning rate per update, whatever the gradient's size).
struct FeatureSpec {
  FeatureKind kind = FeatureKind::Simple;
  int catalog_size = 96;
  int max_items = 10;
  double length_unit_m = 1.0;

  int slotDim() const;     // catalog_size (simple, stack, pile), catalog_size + 7 (complete) or 0 (local)
  int stateDim() const;    // max_items * slotDim()
  int actionDim() const;   // 3 (simple), 6 (complete, stack) or 15 (pile, local)
  int nonZerosPerItem() const;  // at most, in the state block: 1 (simple, stack, pile), 8 (complete) or 0 (local)
  bool hasPileActionBlock() const;  // pile and local
  int inputDim() const { return stateDim() + actionDim(); }
  /// Throws std::invalid_argument naming the field when catalog_size or max_items < 1 or
  /// length_unit_m is not a positive finite number.
  void validate() const;
};

/// A batch of feature vectors: `states` distinct state blocks in compressed sparse columns
/// and one dense action column per sample; sample j's feature vector is
/// [state block sample_state[j] | actions.col(j)].
struct FeatureBatch {
  int state_dim = 0;
  int action_dim = 0;
  std::vector<int> state_start = {0};  // (states + 1): non-zeros of state s are [start[s], start[s+1])
  std::vector<int> state_index;        // row index in [0, state_dim) of each non-zero
  std::vector<float> state_value;      // value of each non-zero
  std::vector<int> sample_state;       // (samples): which state block each sample uses
  Eigen::MatrixXf actions;             // (action_dim x >= samples): columns past samples() unused

  int states() const { return static_cast<int>(state_start.size()) - 1; }
  int samples() const { return static_cast<int>(sample_state.size()); }
  void clear(int state_dim, int action_dim);
  /// Dense copy (input_dim x samples), for tests and debugging.
  Eigen::MatrixXf dense() const;
};

/// Where the target item of an action lies in its state (what the action blocks use).
struct TargetInfo {
  double z_m = 0.0;              // the target's centre-of-mass z
  double below_top_m = 0.0;      // highest centre z in the state minus z_m (>= 0)
  int above_near = 0;            // items higher than the target within kStackRadiusM horizontally
  int above = 0;                 // items higher than the target
  int below_near = 0;            // items lower than the target within kStackRadiusM horizontally (pile)
  double x_m = 0.0, y_m = 0.0;   // the target's centre (pile)
  int ahead = 0;                 // push: items in the corridor it sweeps (pile; FeatureBuilder::pushAhead)
};
/// Horizontal distance of centres within which a higher item counts as stacked above (phi_stack).
inline constexpr double kStackRadiusM = 0.05;
/// A push's corridor (phi_pile): items whose centres lie ahead of the target's by at most the
/// push length plus kPushReachM, and within kPushHalfWidthM of the line through the target's
/// centre along the push direction (about an item's half width: what the pushed item meets),
/// but for those resting on it (higher, centre within kStackRadiusM: they travel with it).
inline constexpr double kPushReachM = 0.05;
inline constexpr double kPushHalfWidthM = 0.04;

/// Builds feature batches for one FeatureSpec. Reuses its scratch buffers (not thread-safe).
class FeatureBuilder {
 public:
  explicit FeatureBuilder(const FeatureSpec& spec);
  const FeatureSpec& spec() const { return spec_; }

  /// Appends the state block of `items` (throws std::invalid_argument for an item id outside
  /// [0, catalog_size), a non-finite pose or more than max_items items); returns its index.
  int addState(FeatureBatch& batch, const ItemPose* items, int item_count);
  int addState(FeatureBatch& batch, const PileState& state) {
    return addState(batch, state.items.data(), static_cast<int>(state.items.size()));
  }
  /// Appends one sample: state block `state` of the batch and the action block of `action`;
  /// `target` describes the action's item in that state (FeatureBuilder::target).
  void addSample(FeatureBatch& batch, int state, const ActionFeatures& action, const TargetInfo& target);

  /// Centre-of-mass z of the first item with `item_id`; throws std::invalid_argument naming
  /// the id when the state does not contain it.
  static double targetZ(const ItemPose* items, int item_count, int item_id);
  /// The first item with `item_id` and the items above it; throws like targetZ.
  static TargetInfo target(const ItemPose* items, int item_count, int item_id);
  /// What addSample() reads of target() for this spec's kind, the rest left 0 (the same
  /// features, at a fraction of the cost for phi_simple and phi_complete); throws like targetZ.
  /// For phi_pile a push also needs its corridor: use the overload taking the action.
  TargetInfo targetFor(const ItemPose* items, int item_count, int item_id) const;
  /// The same for action `action` (what addSample() reads of it for this spec's kind: for
  /// phi_pile also the push's corridor); throws like targetZ.
  TargetInfo targetFor(const ItemPose* items, int item_count, const ActionFeatures& action) const;
  /// Items (other than the target) whose centres lie in the corridor of push `action` (see
  /// kPushReachM); 0 for a grasp. Throws like targetZ.
  static int pushAhead(const ItemPose* items, int item_count, const ActionFeatures& action);

  /// Convenience: a batch with one state and one sample per candidate.
  FeatureBatch build(const PileState& state, const std::vector<ActionFeatures>& candidates);
  /// The full dense feature vector phi(s, a) (input_dim).
  Eigen::VectorXf dense(const PileState& state, const ActionFeatures& action);

 private:
  /// The first item with `item_id`; throws std::invalid_argument naming the id when absent.
  static const ItemPose& findItem(const ItemPose* items, int item_count, int item_id);

  // addState's stages: the state checked (dims, items, ids, finite poses), the items ordered
  // by decreasing height (ties: lower id, then lower index) into order_, and their slots'
  // non-zeros appended to the batch in that order.
  void checkState(const FeatureBatch& batch, const ItemPose* items, int item_count) const;
  void orderByHeight(const ItemPose* items, int item_count);
  void writeSlots(FeatureBatch& batch, const ItemPose* items, int item_count) const;

  FeatureSpec spec_;
  std::vector<int> order_;  // scratch: slot order
};

}  // namespace deepbin
