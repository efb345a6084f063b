// The agent's candidates and choices around the Policy interface (see candidate_policies.hpp).
#include "agent/candidate_policies.hpp"

namespace deepbin::agent {

const std::vector<std::string> kPolicyNames = {"lowest", "highest", "random", "greedy", "greedy_highest", "dqn"};

std::vector<GraspAction> policyCandidates(const Policy& policy, const PileState& state,
                                          const std::vector<PlannedCandidate>& planned) {
  if (!policy.needsPlanner()) return oracleCandidates(state);
  std::vector<GraspAction> actions;
  actions.reserve(planned.size());
  for (const PlannedCandidate& c : planned) actions.push_back(c.grasp);
  return actions;
}

Choice choiceOf(int index, const std::vector<GraspAction>& candidates, const std::vector<PlannedCandidate>& planned) {
  Choice choice;
  if (index < 0 || index >= static_cast<int>(candidates.size())) {
    choice.action.kind = GraspAction::Kind::NoCandidate;
    return choice;
  }
  const auto i = static_cast<std::size_t>(index);
  choice.action = candidates[i];
  if (planned.size() == candidates.size()) choice.grasp_index = planned[i].grasp_index;
  return choice;
}

}  // namespace deepbin::agent
