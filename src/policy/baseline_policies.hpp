// The candidate-based baseline policies of seed §3.5: random (the algorithmic supervisor),
// greedy (highest p_g) and greedy-highest (the candidate whose item is highest in the pile).
#pragma once

#include "mdp/pile_types.hpp"

#include <random>
#include <string>
#include <vector>

namespace deepbin {

enum class BaselinePolicy { Random, Greedy, GreedyHighest };

/// "random" / "greedy" / "greedy_highest"; throws std::invalid_argument naming the value.
BaselinePolicy parseBaselinePolicy(const std::string& name);
const char* toString(BaselinePolicy policy);
/// True for the names parseBaselinePolicy accepts.
bool isBaselinePolicyName(const std::string& name);

/// Index into `candidates` of the policy's choice, or -1 when there is none.
/// - Random: uniform over the candidates (grasps and pushes), one draw from `rng` (none when
///   empty).
/// - Greedy and GreedyHighest choose among the grasps as below whenever there is one; with
///   pushes only, both push the highest item (its first push: ties keep the earlier one).
/// - Greedy: largest p_grasp; ties by the smaller item id, then the earlier candidate.
/// - GreedyHighest: the candidate whose item has the largest centre-of-mass z in `state`;
///   ties by larger p_grasp, then smaller item id. Throws std::invalid_argument when a
///   candidate names an item that is not in `state` (the planner answered another state).
int chooseBaselineCandidate(BaselinePolicy policy, const PileState& state, const std::vector<GraspAction>& candidates,
                            std::mt19937_64& rng);

/// The chosen candidate as an action, or a NoCandidate action (the episode ends, seed
/// §3.1) when `candidates` is empty.
GraspAction chooseBaselineAction(BaselinePolicy policy, const PileState& state,
                                 const std::vector<GraspAction>& candidates, std::mt19937_64& rng);

}  // namespace deepbin
