// The policy interface's shared parts, the oracles and the baselines (see policy.hpp).
#include "policy/policy.hpp"

#include "common/hashing.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace deepbin {

std::mt19937_64 episodePolicyRng(std::uint64_t seed, std::int64_t episode_id) {
  return std::mt19937_64(splitmix64(splitmix64(seed ^ 0x706f6c696379ULL) + static_cast<std::uint64_t>(episode_id)));
}

std::vector<GraspAction> oracleCandidates(const PileState& state) {
  std::vector<GraspAction> candidates;
  candidates.reserve(state.items.size());
  for (const ItemPose& item : state.items) candidates.push_back(oracleRemoveAction(item));
  return candidates;
}

void Policy::chooseMany(const std::vector<PolicyDecision>& decisions, std::vector<int>& choices,
                        std::vector<std::string>& errors) {
  choices.assign(decisions.size(), -1);
  errors.assign(decisions.size(), std::string());
  for (std::size_t i = 0; i < decisions.size(); ++i) {
    try {
      choices[i] = choose(*decisions[i].state, *decisions[i].candidates, *decisions[i].rng);
    } catch (const std::exception& e) {
      choices[i] = -1;
      errors[i] = e.what();
    }
  }
}

int OracleBoundPolicy::choose(const PileState& state, const std::vector<GraspAction>& candidates, std::mt19937_64&) {
  const int slot = chooseOracleSlot(policy_, state);
  if (slot < 0 || candidates.empty()) return -1;
  const int item_id = state.items[static_cast<std::size_t>(slot)].item_id;
  // oracleCandidates are in slot order; look further only for candidates built otherwise.
  if (slot < static_cast<int>(candidates.size()) && candidates[static_cast<std::size_t>(slot)].item_id == item_id &&
      candidates[static_cast<std::size_t>(slot)].kind == GraspAction::Kind::OracleRemove) {
    return slot;
  }
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i].item_id == item_id && candidates[i].kind == GraspAction::Kind::OracleRemove) {
      return static_cast<int>(i);
    }
  }
  throw std::invalid_argument(fmt::format("{}: no oracle removal of item {} among the {} candidates (episode {}, step {})",
                                          toString(policy_), item_id, candidates.size(), state.episode_id,
                                          state.step_index));
}

int BaselineCandidatePolicy::choose(const PileState& state, const std::vector<GraspAction>& candidates,
                                    std::mt19937_64& rng) {
  return chooseBaselineCandidate(policy_, state, candidates, rng);
}

bool isNonLearningPolicyName(const std::string& name) {
  return name == "lowest" || name == "highest" || isBaselinePolicyName(name);
}

std::unique_ptr<Policy> makeNonLearningPolicy(const std::string& name) {
  if (name == "lowest" || name == "highest") return std::make_unique<OracleBoundPolicy>(parseOraclePolicy(name));
  if (isBaselinePolicyName(name)) return std::make_unique<BaselineCandidatePolicy>(parseBaselinePolicy(name));
  throw std::invalid_argument("policy '" + name +
                              "' is not one of: lowest, highest, random, greedy, greedy_highest");
}

}  // namespace deepbin
