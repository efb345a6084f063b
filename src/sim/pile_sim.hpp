// The pile environment on ODE: reset by dropping items into the crate, step by removing
// one item (grasp or oracle), settle to static equilibrium, reward and termination.
// Pipeline of a step: check action -> Bernoulli(p_g) -> lift or delete -> settle ->
// count items that left the crate -> reward -> termination.
#pragma once

#include "catalog/catalog.hpp"
#include "sim/sim_config.hpp"

#include <cstdint>
#include <memory>
#include <random>
#include <vector>

namespace deepbin {

/// Pose of one item of the pile, in the crate frame (origin at the centre of the inner
/// floor, z up); the item frame's origin is its centre of mass.
struct ItemPose {
  int item_id = -1;                 // catalog index
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

struct PileState {
  std::int64_t episode_id = 0;
  int step_index = 0;
  std::vector<ItemPose> items;      // items in the crate, in drop order
};

struct GraspAction {
  enum class Kind { Grasp, OracleRemove, NoCandidate };
  Kind kind = Kind::Grasp;
  int item_id = -1;
  double x_m = 0, y_m = 0, theta_rad = 0, depth_m = 0;  // top-down 4-DOF grasp
  double p_grasp = 0.0;
};

enum class Termination { NotDone, CrateEmpty, NoCandidate, FailedGrasps, PhysicsFailure, StepLimit };
const char* toString(Termination t);

/// Measurements of one settle (after a drop or a removal).
struct SettleStats {
  double sim_s = 0.0;           // simulated time until equilibrium (or the cap)
  bool hit_cap = false;
  double max_penetration_m = 0.0;
  bool exploded = false;
};

struct StepResult {
  GraspAction::Kind action_kind = GraspAction::Kind::Grasp;
  int target_item_id = -1;
  bool grasp_succeeded = false;
  double reward = 0.0;
  std::vector<int> removed_ids;    // the target, lifted or deleted as stuck
  std::vector<int> fell_out_ids;   // left the crate unintentionally
  bool target_was_stuck = false;
  SettleStats settle;
  bool done = false;
  Termination termination = Termination::NotDone;
};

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
  /// `catalog` must outlive the simulator. Throws std::invalid_argument for a bad config
  /// or a catalog with fewer items than `items_per_episode`.
  PileSim(const Catalog& catalog, const SimConfig& config);
  ~PileSim();
  PileSim(const PileSim&) = delete;
  PileSim& operator=(const PileSim&) = delete;

  /// Starts episode `episode_id` with its own generator seeded from (seed, episode_id):
  /// same arguments => bit-identical pile.
  const PileState& reset(std::uint64_t seed, std::int64_t episode_id);
  /// Executes one action. Throws InvalidAction (state unchanged) for an action that is
  /// not finite, names an item not in the crate, or has p_grasp outside [0, 1], or when
  /// the episode is already done.
  StepResult step(const GraspAction& action);

  const PileState& state() const { return state_; }
  bool done() const { return done_; }
  const ResetStats& lastResetStats() const { return reset_stats_; }
  const SimConfig& config() const { return config_; }
  const Catalog& catalog() const { return catalog_; }
  /// Deepest contact among the current contacts [m] (after the last settle).
  double currentMaxPenetration() const;
  /// Debug/testing: place the pile exactly (items in the given poses, velocities zero).
  void placeItems(const std::vector<ItemPose>& items, std::int64_t episode_id = 0);
  /// Simulates until static equilibrium or the cap; refreshes state().
  SettleStats settle();
  /// Fault injection, for tests only: gives every item a linear velocity of `speed_m_s`
  /// (upwards). Above config().explosion_speed_m_s, the next step that simulates (a lift or
  /// settle) finds the physics exploded and ends the episode with PhysicsFailure.
  void injectVelocityForTesting(double speed_m_s);

 private:
  struct World;
  void seedPhysics(std::uint64_t salt);
  void refreshState();
  /// Lifts the item in `slot` kinematically at constant velocity to the lift height
  /// (what rides on it comes along and is gone above gone_z_max_m).
  void liftOut(std::size_t slot, SettleStats& stats);

  const Catalog& catalog_;
  SimConfig config_;
  std::unique_ptr<World> world_;
  PileState state_;
  ResetStats reset_stats_;
  std::mt19937_64 rng_;
  std::uint64_t seed_ = 0;
  bool done_ = true;
  int consecutive_failures_ = 0;
  std::vector<int> fell_out_during_settle_;  // item ids that left the crate in this phase
};

}  // namespace deepbin
