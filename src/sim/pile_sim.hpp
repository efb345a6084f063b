// The pile environment on ODE: reset by dropping items into the crate, step by removing
// one item (grasp or oracle), settle to static equilibrium, reward and termination.
// Pipeline of a step: check action -> Bernoulli(p_g) -> lift or delete -> settle ->
// count items that left the crate -> reward -> termination.
#pragma once

#include "catalog/catalog.hpp"
#include "gripper/gripper.hpp"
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

/// One action of the MDP. A grasp is the full 6-DOF gripper pose at the grasp (a tilted
/// approach, or top-down when gripper_orientation is a rotation about z only) with its
/// 4-DOF summary; a push is the closed gripper placed at a start point beside an item and
/// moved push_length_m along push_direction.
struct GraspAction {
  enum class Kind { Grasp, OracleRemove, NoCandidate, Push };
  Kind kind = Kind::Grasp;
  int item_id = -1;                 // the item grasped (push: the item pushed)
  /// Grasp: the grasp centre (x, y, depth = its height z) and the jaw axis angle about z,
  /// the 4-DOF form of seed §3.1. Push: the fingertip centre at the start of the push.
  double x_m = 0, y_m = 0, theta_rad = 0, depth_m = 0;
  double p_grasp = 0.0;             // grasp success probability (push: 0)
  /// World (crate frame) from gripper frame (gripper/gripper.hpp: x the jaw axis, z the
  /// approach axis pointing away from the item). Top-down: rotation about z by theta_rad.
  Eigen::Quaterniond gripper_orientation = Eigen::Quaterniond::Identity();
  double opening_m = 0.0;           // jaw opening at the grasp (the contact width); push: 0
  Eigen::Vector3d push_direction = Eigen::Vector3d::UnitX();  // push: horizontal unit vector
  double push_length_m = 0.0;       // push: distance moved along push_direction [m]
};

/// Angle between the action's approach (gripper -z) and straight down [rad]: 0 top-down.
double approachTiltRad(const GraspAction& action);

/// pybullet's getQuaternionFromEuler([roll, pitch, yaw]) (Bullet's setEulerZYX): the
/// rotation Rz(yaw) Ry(pitch) Rx(roll) [rad].
Eigen::Quaterniond eulerXyzQuaternion(double roll_rad, double pitch_rad, double yaw_rad);

enum class Termination { NotDone, CrateEmpty, NoCandidate, NoRemovalStreak, PhysicsFailure, StepLimit };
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
  /// not finite, names an item not in the crate, has p_grasp outside [0, 1], a push whose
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
  /// Moves the closed gripper, a kinematic body, from the action's start pose along its
  /// push direction at push_speed_m_s for push_length_m; what it touches responds.
  void pushAlong(const GraspAction& action, SettleStats& stats);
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
