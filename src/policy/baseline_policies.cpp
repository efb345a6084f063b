// Random, greedy and greedy-highest candidate policies (see baseline_policies.hpp).
#include "policy/baseline_policies.hpp"

#include <fmt/format.h>

#include <stdexcept>
#include <unordered_map>

namespace deepbin {

BaselinePolicy parseBaselinePolicy(const std::string& name) {
  if (name == "random") return BaselinePolicy::Random;
  if (name == "greedy") return BaselinePolicy::Greedy;
  if (name == "greedy_highest") return BaselinePolicy::GreedyHighest;
  throw std::invalid_argument("baseline policy '" + name + "' is not one of: random, greedy, greedy_highest");
}

bool isBaselinePolicyName(const std::string& name) {
  return name == "random" || name == "greedy" || name == "greedy_highest";
}

const char* toString(BaselinePolicy policy) {
  switch (policy) {
    case BaselinePolicy::Random: return "random";
    case BaselinePolicy::Greedy: return "greedy";
    case BaselinePolicy::GreedyHighest: return "greedy_highest";
  }
  return "unknown";
}

namespace {

int chooseGreedy(const std::vector<GraspAction>& candidates) {
  int best = 0;
  for (int i = 1; i < static_cast<int>(candidates.size()); ++i) {
    const GraspAction& c = candidates[i];
    const GraspAction& b = candidates[best];
    if (c.p_grasp > b.p_grasp || (c.p_grasp == b.p_grasp && c.item_id < b.item_id)) best = i;
  }
  return best;
}

int chooseGreedyHighest(const PileState& state, const std::vector<GraspAction>& candidates) {
  std::unordered_map<int, double> z_of_item;
  for (const ItemPose& item : state.items) z_of_item[item.item_id] = item.position_m.z();
  std::vector<double> z(candidates.size());
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const auto it = z_of_item.find(candidates[i].item_id);
    if (it == z_of_item.end()) {
      throw std::invalid_argument(fmt::format("greedy_highest: candidate {} names item {}, which is not in the pile "
                                              "state (episode {}, step {})",
                                              i, candidates[i].item_id, state.episode_id, state.step_index));
    }
    z[i] = it->second;
  }
  int best = 0;
  for (int i = 1; i < static_cast<int>(candidates.size()); ++i) {
    const GraspAction& c = candidates[i];
    const GraspAction& b = candidates[best];
    const bool better = z[i] > z[best] ||
                        (z[i] == z[best] && (c.p_grasp > b.p_grasp || (c.p_grasp == b.p_grasp && c.item_id < b.item_id)));
    if (better) best = i;
  }
  return best;
}

}  // namespace

int chooseBaselineCandidate(BaselinePolicy policy, const PileState& state, const std::vector<GraspAction>& candidates,
                            std::mt19937_64& rng) {
  if (candidates.empty()) return -1;
  if (policy == BaselinePolicy::Random) {
    std::uniform_int_distribution<int> pick(0, static_cast<int>(candidates.size()) - 1);
    return pick(rng);
  }
  // Greedy and greedy_highest grasp whenever they can; with pushes only, they push the
  // highest item, its first push in the planner's order (towards the crate centre, then away
  // from its nearest neighbour): greedy_highest's rule applied to the pushes.
  std::vector<GraspAction> grasps;
  std::vector<int> grasp_index;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i].kind != GraspAction::Kind::Push) {
      grasps.push_back(candidates[i]);
      grasp_index.push_back(static_cast<int>(i));
    }
  }
  if (grasps.empty()) return chooseGreedyHighest(state, candidates);
  switch (policy) {
    case BaselinePolicy::Random: break;
    case BaselinePolicy::Greedy: return grasp_index[static_cast<std::size_t>(chooseGreedy(grasps))];
    case BaselinePolicy::GreedyHighest: return grasp_index[static_cast<std::size_t>(chooseGreedyHighest(state, grasps))];
  }
  throw std::invalid_argument(fmt::format("chooseBaselineCandidate: unknown policy {}", static_cast<int>(policy)));
}

GraspAction chooseBaselineAction(BaselinePolicy policy, const PileState& state,
                                 const std::vector<GraspAction>& candidates, std::mt19937_64& rng) {
  const int index = chooseBaselineCandidate(policy, state, candidates, rng);
  if (index < 0) {
    GraspAction none;
    none.kind = GraspAction::Kind::NoCandidate;
    return none;
  }
  return candidates[static_cast<std::size_t>(index)];
}

}  // namespace deepbin
