// The agent's policies: oracles, baselines over the planner's candidates, batched DQN choice.
#include "agent/candidate_policies.hpp"

#include "common/hashing.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace deepbin::agent {

const std::vector<std::string> kPolicyNames = {"lowest", "highest", "random", "greedy", "greedy_highest", "dqn"};

void Policy::chooseMany(const std::vector<Decision>& decisions, std::vector<Choice>& choices,
                        std::vector<std::string>& errors) {
  choices.assign(decisions.size(), Choice{});
  errors.assign(decisions.size(), std::string());
  for (std::size_t i = 0; i < decisions.size(); ++i) {
    try {
      choices[i] = choose(*decisions[i].state, *decisions[i].candidates);
    } catch (const std::exception& e) {
      errors[i] = e.what();
    }
  }
}

Choice OracleBoundPolicy::choose(const PileState& state, const std::vector<PlannedCandidate>&) {
  return {chooseOracleAction(policy_, state), -1};
}

Choice CandidateBaselinePolicy::choose(const PileState& state, const std::vector<PlannedCandidate>& candidates) {
  std::vector<GraspAction> actions;
  actions.reserve(candidates.size());
  for (const PlannedCandidate& c : candidates) actions.push_back(c.grasp);
  Fnv1a64 hash;
  hash.integer(seed_);
  hash.integer(static_cast<std::uint64_t>(state.episode_id));
  hash.integer(static_cast<std::uint64_t>(state.step_index));
  for (const ItemPose& item : state.items) {
    hash.integer(static_cast<std::uint64_t>(item.item_id));
    hash.matrix(item.position_m);
    hash.matrix(item.orientation.coeffs());
  }
  std::mt19937_64 rng(splitmix64(hash.value()));
  const int index = chooseBaselineCandidate(policy_, state, actions, rng);
  if (index < 0) {
    Choice none;
    none.action.kind = GraspAction::Kind::NoCandidate;
    return none;
  }
  return {candidates[static_cast<std::size_t>(index)].grasp, candidates[static_cast<std::size_t>(index)].grasp_index};
}

DqnPolicy::DqnPolicy(DqnAgent& agent, bool explore, std::uint64_t seed)
    : agent_(agent), explore_(explore),
      builder_(agent.featureSpec()),
      rng_(splitmix64(seed ^ 0x6261746368656421ULL)) {}

Choice DqnPolicy::choose(const PileState& state, const std::vector<PlannedCandidate>& candidates) {
  if (candidates.empty()) {
    Choice none;
    none.action.kind = GraspAction::Kind::NoCandidate;
    return none;
  }
  std::vector<ActionFeatures> features;
  features.reserve(candidates.size());
  for (const PlannedCandidate& c : candidates) features.push_back(toActionFeatures(c.grasp));
  ++forward_passes_;
  const std::size_t index = static_cast<std::size_t>(agent_.selectAction(state, features, explore_));
  return {candidates[index].grasp, candidates[index].grasp_index};
}

void DqnPolicy::chooseMany(const std::vector<Decision>& decisions, std::vector<Choice>& choices,
                           std::vector<std::string>& errors) {
  if (decisions.size() <= 1) {
    Policy::chooseMany(decisions, choices, errors);
    return;
  }
  const std::size_t n = decisions.size();
  choices.assign(n, Choice{});
  errors.assign(n, std::string());
  const FeatureSpec& spec = builder_.spec();  // the agent's own
  batch_.clear(spec.stateDim(), spec.actionDim());
  std::vector<int> first_sample(n, -1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double epsilon = agent_.epsilon();
  for (std::size_t i = 0; i < n; ++i) {
    const PileState& state = *decisions[i].state;
    const std::vector<PlannedCandidate>& candidates = *decisions[i].candidates;
    if (candidates.empty()) {
      choices[i].action.kind = GraspAction::Kind::NoCandidate;
      continue;
    }
    if (explore_ && unit(rng_) < epsilon) {
      std::uniform_int_distribution<int> pick(0, static_cast<int>(candidates.size()) - 1);
      const PlannedCandidate& c = candidates[static_cast<std::size_t>(pick(rng_))];
      choices[i] = {c.grasp, c.grasp_index};
      continue;
    }
    // Validate before appending, so a bad decision cannot leave a half-built block.
    if (static_cast<int>(state.items.size()) > spec.max_items) {
      errors[i] = fmt::format("{} items, the network has {} item slots", state.items.size(), spec.max_items);
      continue;
    }
    std::vector<ActionFeatures> actions(candidates.size());
    std::vector<TargetInfo> targets(candidates.size());
    try {
      for (std::size_t k = 0; k < candidates.size(); ++k) {
        actions[k] = toActionFeatures(candidates[k].grasp);
        targets[k] = builder_.targetFor(state.items.data(), static_cast<int>(state.items.size()), actions[k]);
      }
    } catch (const std::exception& e) {
      errors[i] = e.what();
      continue;
    }
    const int block = builder_.addState(batch_, state);
    first_sample[i] = batch_.samples();
    for (std::size_t k = 0; k < candidates.size(); ++k) builder_.addSample(batch_, block, actions[k], targets[k]);
  }
  if (batch_.samples() == 0) return;
  agent_.onlineQ(batch_, q_);
  ++forward_passes_;
  std::size_t states = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (first_sample[i] < 0) continue;
    ++states;
    const std::vector<PlannedCandidate>& candidates = *decisions[i].candidates;
    std::size_t best = 0;
    for (std::size_t k = 1; k < candidates.size(); ++k) {
      if (q_(first_sample[i] + static_cast<int>(k)) > q_(first_sample[i] + static_cast<int>(best))) best = k;
    }
    choices[i] = {candidates[best].grasp, candidates[best].grasp_index};
  }
  if (states > 1) batched_decisions_ += states;
  largest_batch_ = std::max(largest_batch_, states);
}

std::unique_ptr<Policy> makeNonLearningPolicy(const std::string& name, std::uint64_t seed) {
  if (name == "lowest" || name == "highest") {
    return std::make_unique<OracleBoundPolicy>(parseOraclePolicy(name));
  }
  if (isBaselinePolicyName(name)) {
    // Offset the seed so the policy's draws are not the simulator's (which uses --seed too).
    return std::make_unique<CandidateBaselinePolicy>(parseBaselinePolicy(name), seed ^ 0xa5e17b01c3d2f987ULL);
  }
  throw std::invalid_argument("--policy '" + name + "' is not a known policy");
}

}  // namespace deepbin::agent
