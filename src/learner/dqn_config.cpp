// DqnConfig: schedules, loss names, validation; the replay settings it implies.
#include "learner/dqn_config.hpp"

#include "learner/dqn_agent.hpp"
#include "learner/replay_buffer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace deepbin {

double LinearSchedule::value(std::int64_t t) const {
  if (steps <= 0 || t >= steps) return end;
  const double fraction = std::clamp(static_cast<double>(t) / static_cast<double>(steps), 0.0, 1.0);
  return start + (end - start) * fraction;
}

LossKind parseLossKind(const std::string& name) {
  if (name == "huber") return LossKind::Huber;
  if (name == "mse") return LossKind::Mse;
  throw std::invalid_argument(fmt::format("loss '{}': expected 'huber' or 'mse'", name));
}

const char* toString(LossKind kind) { return kind == LossKind::Huber ? "huber" : "mse"; }

BehaviourKind parseBehaviourKind(const std::string& name) {
  if (name == "self") return BehaviourKind::Self;
  if (name == "greedy") return BehaviourKind::Greedy;
  if (name == "greedy_highest") return BehaviourKind::GreedyHighest;
  throw std::invalid_argument(fmt::format("behaviour '{}': expected 'self', 'greedy' or 'greedy_highest'", name));
}

const char* toString(BehaviourKind kind) {
  switch (kind) {
    case BehaviourKind::Self: return "self";
    case BehaviourKind::Greedy: return "greedy";
    case BehaviourKind::GreedyHighest: return "greedy_highest";
  }
  return "?";
}

BootstrapKind parseBootstrapKind(const std::string& name) {
  if (name == "max") return BootstrapKind::Max;
  if (name == "behaviour") return BootstrapKind::Behaviour;
  throw std::invalid_argument(fmt::format("bootstrap '{}': expected 'max' or 'behaviour'", name));
}

const char* toString(BootstrapKind kind) { return kind == BootstrapKind::Max ? "max" : "behaviour"; }

void DqnConfig::validate() const {
  auto positive = [](const char* field, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) throw std::invalid_argument(fmt::format("DqnConfig.{} = {} must be > 0", field, v));
  };
  positive("batch_size", batch_size);
  positive("replay_capacity", replay_capacity);
  positive("target_update_every", target_update_every);
  positive("learn_every", learn_every);
  positive("learning_rate_start", learning_rate_start);
  positive("learning_rate_end", learning_rate_end);
  positive("huber_delta", huber_delta);
  positive("hidden1", hidden1);
  positive("hidden2", hidden2);
  positive("max_items", max_items);
  positive("max_candidates", max_candidates);
  positive("feature_length_unit_m", feature_length_unit_m);
  positive("priority_epsilon", priority_epsilon);
  if (!(priority_alpha >= 0.0 && priority_alpha <= 1.0)) {
    throw std::invalid_argument(fmt::format("DqnConfig.priority_alpha = {} must be in [0, 1]", priority_alpha));
  }
  for (const auto& [field, beta] : {std::pair{"priority_beta_start", priority_beta_start}, std::pair{"priority_beta_end", priority_beta_end}}) {
    if (!(beta >= 0.0 && beta <= 1.0)) throw std::invalid_argument(fmt::format("DqnConfig.{} = {} must be in [0, 1]", field, beta));
  }
  if (ensemble_size < 1 || ensemble_size > 64) {
    throw std::invalid_argument(fmt::format("DqnConfig.ensemble_size = {} must be in [1, 64]", ensemble_size));
  }
  if (priority_beta_steps < 0) {
    throw std::invalid_argument(fmt::format("DqnConfig.priority_beta_steps = {} must be >= 0", priority_beta_steps));
  }
  if (learning_starts < 0) throw std::invalid_argument(fmt::format("DqnConfig.learning_starts = {} must be >= 0", learning_starts));
  if (!(gamma >= 0.0 && gamma <= 1.0)) throw std::invalid_argument(fmt::format("DqnConfig.gamma = {} must be in [0, 1]", gamma));
  if (!(epsilon_start >= 0.0 && epsilon_start <= 1.0)) {
    throw std::invalid_argument(fmt::format("DqnConfig.epsilon_start = {} must be in [0, 1]", epsilon_start));
  }
  if (!(epsilon_end >= 0.0 && epsilon_end <= 1.0)) {
    throw std::invalid_argument(fmt::format("DqnConfig.epsilon_end = {} must be in [0, 1]", epsilon_end));
  }
  if (lr_decay_steps < 0) throw std::invalid_argument(fmt::format("DqnConfig.lr_decay_steps = {} must be >= 0", lr_decay_steps));
  if (epsilon_decay_steps < 0) {
    throw std::invalid_argument(fmt::format("DqnConfig.epsilon_decay_steps = {} must be >= 0", epsilon_decay_steps));
  }
  if (bootstrap == BootstrapKind::Behaviour && behaviour == BehaviourKind::Self) {
    throw std::invalid_argument("DqnConfig.bootstrap = \"behaviour\" needs a baseline rule as behaviour "
                                "(\"greedy\" or \"greedy_highest\"), not \"self\"");
  }
  if (!(uncertainty_penalty >= 0.0 && uncertainty_penalty <= 100.0)) {
    throw std::invalid_argument(fmt::format("DqnConfig.uncertainty_penalty = {} must be in [0, 100]", uncertainty_penalty));
  }
  optimizer.validate();
  replayConfigFor(*this).validate();
}

ReplayConfig replayConfigFor(const DqnConfig& config) {
  ReplayConfig r;
  r.capacity = config.replay_capacity;
  r.max_items = config.max_items;
  r.max_candidates = config.max_candidates;
  r.prioritized = config.prioritized_replay;
  return r;
}

}  // namespace deepbin
