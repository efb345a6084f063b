// The [learner] table of the run config: the DQN settings of seed Table 1 (DqnConfig) and the
// learning curve's running-average window; gamma is [sim] gamma.
#include "config/learner_table.hpp"

#include <fmt/format.h>

#include <limits>

namespace deepbin {

using config::TableReader;
using config::TableWriter;

namespace {
void readSteps(TableReader& t, const char* key, std::int64_t& value) {
  std::uint64_t v = static_cast<std::uint64_t>(value);
  t.read(key, v);
  if (v > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    throw ConfigError(fmt::format("[{}] {} = {}: out of range (at most 2^63 - 1)", t.tablePath(), key, v));
  }
  value = static_cast<std::int64_t>(v);
}
}  // namespace

void readLearner(TableReader& t, LearnerSettings& l) {
  DqnConfig& d = l.dqn;
  t.read("batch_size", d.batch_size);
  t.read("replay_capacity", d.replay_capacity);
  t.read("target_update_every", d.target_update_every);
  t.read("learn_every", d.learn_every);
  t.read("learning_starts", d.learning_starts);
  t.read("learning_rate_start", d.learning_rate_start);
  t.read("learning_rate_end", d.learning_rate_end);
  readSteps(t, "lr_decay_steps", d.lr_decay_steps);
  t.read("epsilon_start", d.epsilon_start);
  t.read("epsilon_end", d.epsilon_end);
  readSteps(t, "epsilon_decay_steps", d.epsilon_decay_steps);
  std::string loss = toString(d.loss);
  t.read("loss", loss);
  std::string optimizer = toString(d.optimizer.kind);
  t.read("optimizer", optimizer);
  t.read("huber_delta", d.huber_delta);
  t.read("double_dqn", d.double_dqn);
  t.read("hidden1", d.hidden1);
  t.read("hidden2", d.hidden2);
  t.read("feature_length_unit_m", d.feature_length_unit_m);
  t.read("prioritized_replay", d.prioritized_replay);
  t.read("priority_alpha", d.priority_alpha);
  t.read("priority_beta_start", d.priority_beta_start);
  t.read("priority_beta_end", d.priority_beta_end);
  readSteps(t, "priority_beta_steps", d.priority_beta_steps);
  t.read("priority_epsilon", d.priority_epsilon);
  t.read("tied_slot_init", d.tied_slot_init);
  t.read("ensemble_size", d.ensemble_size);
  std::string behaviour = toString(d.behaviour);
  t.read("behaviour", behaviour);
  std::string bootstrap = toString(d.bootstrap);
  t.read("bootstrap", bootstrap);
  t.read("uncertainty_penalty", d.uncertainty_penalty);
  t.read("running_average_episodes", l.running_average_episodes);
  t.finish();
  t.validate([&] {
    try {
      d.loss = parseLossKind(loss);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("loss: {}", e.what()));  // names the key for TableReader::validate
    }
    try {
      d.optimizer.kind = parseOptimizerKind(optimizer);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("optimizer: {}", e.what()));
    }
    try {
      d.behaviour = parseBehaviourKind(behaviour);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("behaviour: {}", e.what()));
    }
    try {
      d.bootstrap = parseBootstrapKind(bootstrap);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("bootstrap: {}", e.what()));
    }
    d.validate();
    if (l.running_average_episodes < 1) {
      throw std::invalid_argument(
          fmt::format("running_average_episodes must be >= 1, got {}", l.running_average_episodes));
    }
  });
}

void writeLearner(TableWriter& t, const LearnerSettings& l) {
  const DqnConfig& d = l.dqn;
  t.write("batch_size", d.batch_size);
  t.write("replay_capacity", d.replay_capacity);
  t.write("target_update_every", d.target_update_every);
  t.write("learn_every", d.learn_every);
  t.write("learning_starts", d.learning_starts);
  t.write("learning_rate_start", d.learning_rate_start);
  t.write("learning_rate_end", d.learning_rate_end);
  t.write("lr_decay_steps", static_cast<std::uint64_t>(d.lr_decay_steps));
  t.write("epsilon_start", d.epsilon_start);
  t.write("epsilon_end", d.epsilon_end);
  t.write("epsilon_decay_steps", static_cast<std::uint64_t>(d.epsilon_decay_steps));
  t.write("loss", std::string(toString(d.loss)));
  t.write("optimizer", std::string(toString(d.optimizer.kind)));
  t.write("huber_delta", d.huber_delta);
  t.write("double_dqn", d.double_dqn);
  t.write("hidden1", d.hidden1);
  t.write("hidden2", d.hidden2);
  t.write("feature_length_unit_m", d.feature_length_unit_m);
  t.write("prioritized_replay", d.prioritized_replay);
  t.write("priority_alpha", d.priority_alpha);
  t.write("priority_beta_start", d.priority_beta_start);
  t.write("priority_beta_end", d.priority_beta_end);
  t.write("priority_beta_steps", static_cast<std::uint64_t>(d.priority_beta_steps));
  t.write("priority_epsilon", d.priority_epsilon);
  t.write("tied_slot_init", d.tied_slot_init);
  t.write("ensemble_size", d.ensemble_size);
  t.write("behaviour", std::string(toString(d.behaviour)));
  t.write("bootstrap", std::string(toString(d.bootstrap)));
  t.write("uncertainty_penalty", d.uncertainty_penalty);
  t.write("running_average_episodes", l.running_average_episodes);
}

}  // namespace deepbin
