// The plain state, action and step-result structs of the pile MDP (Eigen only), shared by the
// simulator, planner, learner, agent, rollouts and the LCM edge without the physics engine.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace deepbin {

/// The largest reward per item, in size, an MDP may give (SimConfig's reward_removed and
/// reward_fell_out): bounds what a step's reward can be (transport's validation).
inline constexpr double kMaxRewardPerItem = 1000.0;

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

}  // namespace deepbin
