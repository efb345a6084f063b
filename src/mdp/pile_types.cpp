// The pile MDP structs' helpers: approach tilt of an action, names of terminations.
#include "mdp/pile_types.hpp"

#include <algorithm>
#include <cmath>

namespace deepbin {

double approachTiltRad(const GraspAction& action) {
  const Eigen::Vector3d approach_up = action.gripper_orientation.normalized() * Eigen::Vector3d::UnitZ();
  return std::acos(std::clamp(approach_up.z(), -1.0, 1.0));
}

const char* toString(Termination t) {
  switch (t) {
    case Termination::NotDone: return "not_done";
    case Termination::CrateEmpty: return "crate_empty";
    case Termination::NoCandidate: return "no_candidate";
    case Termination::NoRemovalStreak: return "no_removal_streak";
    case Termination::PhysicsFailure: return "physics_failure";
    case Termination::StepLimit: return "step_limit";
  }
  return "unknown";
}

}  // namespace deepbin
