// The agent's side of the one Policy interface (policy/policy.hpp): the planner's candidates
// as the agent receives them (with each grasp's index in its item's list, for the log), the
// decision sent back, and the translation between the two.
#pragma once

#include "learner/dqn_policy.hpp"
#include "mdp/pile_types.hpp"
#include "policy/policy.hpp"

#include <string>
#include <vector>

namespace deepbin::agent {

using deepbin::DqnPolicy;
using deepbin::Policy;

/// The policy names deepbin_agent accepts (--policy).
extern const std::vector<std::string> kPolicyNames;

/// One planned grasp as the planner sends it (kind is always Grasp).
struct PlannedCandidate {
  GraspAction grasp;
  int grasp_index = -1;  // index into the item's grasp list
};

/// The decision of one step: the action and, for a planned grasp, its index in the item's
/// grasp list (sent along for the log).
struct Choice {
  GraspAction action;
  int grasp_index = -1;
};

/// The candidates a policy chooses among: the planned grasps' actions when it needs the
/// planner, else oracleCandidates(state).
std::vector<GraspAction> policyCandidates(const Policy& policy, const PileState& state,
                                          const std::vector<PlannedCandidate>& planned);

/// The Choice of candidate `index` (-1: the NoCandidate action that ends the episode);
/// `planned` gives a planned grasp's index, when the candidates are the planned ones.
Choice choiceOf(int index, const std::vector<GraspAction>& candidates, const std::vector<PlannedCandidate>& planned);

}  // namespace deepbin::agent
