// The pile environment on ODE: reset by dropping items into the crate, step by removing
// one item (grasp or oracle), settle to static equilibrium, reward and termination.
// Pipeline of a step: check action -> Bernoulli(p_g) -> lift or delete -> settle ->
// count items that left the crate -> reward -> termination.
#pragma once

#include "catalog/catalog.hpp"
#include "gripper/gripper.hpp"
#include "mdp/pile_types.hpp"
#include "sim/sim_config.hpp"

#include <cstdint>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

namespace deepbin {

/// pybullet's getQuaternionFromEuler([roll, pitch, yaw]) (Bullet's setEulerZYX): the
/// rotation Rz(yaw) Ry(pitch) Rx(roll) [rad].
Eigen::Quaterniond eulerXyzQuaternion(double roll_rad, double pitch_rad, double yaw_rad);

struct ResetStats {
  std::vector<SettleStats> drops;  // one per dropped item
  int items_lost = 0;              // dropped items that did not end up in the crate
  bool exploded = false;
};

class InvalidAction : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class PileSim {
 public:
  /// `catalog` must outlive the simulator. `gripper` is the pusher of push actions (the
  /// closed fingers, palm and wrist stub). Throws std::invalid_argument for a bad config or
  /// gripper, or a catalog with fewer items than `items_per_episode`.
  PileSim(const Catalog& catalog, const SimConfig& config, const ParallelJawGripper& gripper = {});
  ~PileSim();
  PileSim(const PileSim&) = delete;
  PileSim& operator=(const PileSim&) = delete;

  /// Starts episode `episode_id` with its own generator seeded from (seed, episode_id):
  /// same arguments => bit-identical pile.
  const PileState& reset(std::uint64_t seed, std::int64_t episode_id);
  /// Executes one action. Throws InvalidAction (state unchanged) for an action that is
  /// not finite, lies outside the crate's workspace (mdp/crate.hpp), names an item not in
  /// the crate, has p_grasp outside [0, 1], a push whose
  /// direction is not a horizontal unit vector or whose length is not in (0, 0.5] m, or
  /// when the episode is already done.
  StepResult step(const GraspAction& action);

  const PileState& state() const { return state_; }
  bool done() const { return done_; }
  const ResetStats& lastResetStats() const { return reset_stats_; }
  const SimConfig& config() const { return config_; }
  const Catalog& catalog() const { return catalog_; }
  /// Deepest contact among the current contacts [m] (after the last settle).
  double currentMaxPenetration() const;
  /// Debug/testing: place the pile exactly (items in the given poses, velocities zero).
  /// Throws std::invalid_argument for an id outside the catalog or a pose that is not a unit
  /// quaternion with its position inside the crate's workspace.
  void placeItems(const std::vector<ItemPose>& items, std::int64_t episode_id = 0);
  /// Simulates until static equilibrium or the cap; refreshes state().
  SettleStats settle();
  /// Fault injection, for tests only: gives every item a linear velocity of `speed_m_s`
  /// (upwards). Above config().explosion_speed_m_s, the next step that simulates (a lift or
  /// settle) finds the physics exploded and ends the episode with PhysicsFailure.
  void injectVelocityForTesting(double speed_m_s);

 private:
  struct World;
  /// Where a dropped item starts: above what is under its footprint, falling at the speed
  /// gained from the drop height.
  struct DropPose {
    Eigen::Vector3d position_m;
    Eigen::Quaterniond orientation;
    double impact_speed_m_s;
  };
  // The stages of reset: seed and clear; the items' drop order; one item's drop pose; one
  // item dropped and settled (false: the physics exploded); what bounced out removed.
  void beginEpisode(std::uint64_t seed, std::int64_t episode_id);
  std::vector<int> shuffledItemOrder();
  DropPose drawDropPose(int item_id);
  bool dropItem(int item_id, int attempt, std::int64_t episode_id);
  void removeItemsOutsideCrate(std::int64_t episode_id);
  void seedPhysics(std::uint64_t salt);
  void refreshState();
  /// Lifts the item in `slot` kinematically at constant velocity to the lift height
  /// (what rides on it comes along and is gone above gone_z_max_m).
  void liftOut(std::size_t slot, SettleStats& stats);
  /// Moves the closed gripper, a kinematic body, from the action's start pose along its
  /// push direction at push_speed_m_s for push_length_m; what it touches responds.
  void pushAlong(const GraspAction& action, SettleStats& stats);
  /// step()'s stages. Throws InvalidAction for an action that cannot be executed (episode
  /// over, non-finite or out-of-range fields, an item not in the crate); returns the target's
  /// slot (the pile's size for NoCandidate).
  std::size_t validateAction(const GraspAction& action) const;
  /// Settles the pile and adds that settle to `stats`.
  void settleAfter(SettleStats& stats);
  void pushStep(const GraspAction& action, StepResult& result);
  /// The grasp's success draw (an oracle removal always succeeds), then the lift and settle.
  void graspStep(const GraspAction& action, std::size_t target_slot, StepResult& result);
  /// Removes the items that left the crate in this step into result.fell_out_ids, with their
  /// reward.
  void collectFallen(StepResult& result);
  /// Step index, state and termination after the action; returns `result`.
  StepResult finishStep(StepResult& result);

  const Catalog& catalog_;
  SimConfig config_;
  ParallelJawGripper gripper_;
  std::unique_ptr<World> world_;
  PileState state_;
  ResetStats reset_stats_;
  std::mt19937_64 rng_;
  std::uint64_t seed_ = 0;
  bool done_ = true;
  int actions_without_removal_ = 0;
  std::vector<int> fell_out_during_settle_;  // item ids that left the crate in this phase
};

}  // namespace deepbin
