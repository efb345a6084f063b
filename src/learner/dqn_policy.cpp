// The dqn policy: single choices through DqnAgent::selectAction, batched ones in one forward pass.
#include "learner/dqn_policy.hpp"

#include "common/hashing.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace deepbin {

BaselinePolicy baselineOf(BehaviourKind behaviour) {
  switch (behaviour) {
    case BehaviourKind::Greedy: return BaselinePolicy::Greedy;
    case BehaviourKind::GreedyHighest: return BaselinePolicy::GreedyHighest;
    case BehaviourKind::Self: break;
  }
  throw std::invalid_argument("baselineOf: behaviour 'self' is the networks, not a baseline rule");
}

int ruleChoice(BehaviourKind behaviour, const PileState& state, const std::vector<GraspAction>& candidates) {
  // Greedy and GreedyHighest draw nothing: one idle generator per thread, not one per call.
  thread_local std::mt19937_64 unused;
  return chooseBaselineCandidate(baselineOf(behaviour), state, candidates, unused);
}

std::vector<ActionFeatures> bootstrapCandidates(const DqnConfig& config, const PileState& next_state,
                                                const std::vector<GraspAction>& next_candidates) {
  if (config.bootstrap == BootstrapKind::Max || next_candidates.empty()) return toActionFeatures(next_candidates);
  const int index = ruleChoice(config.behaviour, next_state, next_candidates);
  return {toActionFeatures(next_candidates[static_cast<std::size_t>(index)])};
}

DqnPolicy::DqnPolicy(DqnAgent& agent, bool explore, std::uint64_t seed)
    : agent_(agent), explore_(explore), builder_(agent.featureSpec()),
      rng_(splitmix64(seed ^ 0x6261746368656421ULL)) {}

int DqnPolicy::choose(const PileState& state, const std::vector<GraspAction>& candidates, std::mt19937_64&) {
  if (candidates.empty()) return -1;
  if (explore_ && agent_.config().behaviour != BehaviourKind::Self) {
    const int random = agent_.drawExploration(static_cast<int>(candidates.size()));
    return random >= 0 ? random : ruleChoice(agent_.config().behaviour, state, candidates);
  }
  ++forward_passes_;
  return agent_.selectAction(state, toActionFeatures(candidates), explore_);
}

void DqnPolicy::chooseMany(const std::vector<PolicyDecision>& decisions, std::vector<int>& choices,
                           std::vector<std::string>& errors) {
  if (decisions.size() <= 1) {
    Policy::chooseMany(decisions, choices, errors);
    return;
  }
  const std::size_t n = decisions.size();
  choices.assign(n, -1);
  errors.assign(n, std::string());
  const FeatureSpec& spec = builder_.spec();  // the agent's own
  batch_.clear(spec.stateDim(), spec.actionDim());
  std::vector<int> first_sample(n, -1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double epsilon = agent_.epsilon();
  for (std::size_t i = 0; i < n; ++i) {
    const PileState& state = *decisions[i].state;
    const std::vector<GraspAction>& candidates = *decisions[i].candidates;
    if (candidates.empty()) continue;
    if (explore_ && unit(rng_) < epsilon) {
      std::uniform_int_distribution<int> pick(0, static_cast<int>(candidates.size()) - 1);
      choices[i] = pick(rng_);
      continue;
    }
    if (explore_ && agent_.config().behaviour != BehaviourKind::Self) {
      try {
        choices[i] = ruleChoice(agent_.config().behaviour, state, candidates);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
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
        actions[k] = toActionFeatures(candidates[k]);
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
  agent_.actionScores(batch_, q_);
  ++forward_passes_;
  std::size_t states = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (first_sample[i] < 0) continue;
    ++states;
    const std::size_t count = decisions[i].candidates->size();
    std::size_t best = 0;
    for (std::size_t k = 1; k < count; ++k) {
      if (q_(first_sample[i] + static_cast<int>(k)) > q_(first_sample[i] + static_cast<int>(best))) best = k;
    }
    choices[i] = static_cast<int>(best);
  }
  if (states > 1) batched_decisions_ += states;
  largest_batch_ = std::max(largest_batch_, states);
}

}  // namespace deepbin
