// The DQN's settings (seed Table 1 defaults) with their schedules and validation, apart from
// the agent (learner/dqn_agent.hpp) so that configuration code (src/config) includes only this.
#pragma once

#include "learner/optimizer_config.hpp"

#include <cstdint>
#include <string>

namespace deepbin {

/// value(t) = start + (end - start) * min(t / steps, 1); steps = 0 gives `end` at once.
struct LinearSchedule {
  double start = 1.0;
  double end = 0.1;
  std::int64_t steps = 20000;
  double value(std::int64_t t) const;
};

enum class LossKind { Huber, Mse };
LossKind parseLossKind(const std::string& name);
const char* toString(LossKind kind);

/// Who acts while training, besides the ε-random actions: the networks themselves (the seed's
/// DQN), or a baseline rule (policy/baseline_policies.hpp) whose experience the networks learn from.
enum class BehaviourKind { Self, Greedy, GreedyHighest };
/// "self" / "greedy" / "greedy_highest"; throws std::invalid_argument naming the value otherwise.
BehaviourKind parseBehaviourKind(const std::string& name);
const char* toString(BehaviourKind kind);

/// What a TD target bootstraps on in the next state: the best candidate by the target network
/// (Q-learning: q*), or the candidate the behaviour rule would take there (q of that rule; the
/// greedy policy over it is one step of policy improvement over the rule).
enum class BootstrapKind { Max, Behaviour };
/// "max" / "behaviour"; throws std::invalid_argument naming the value otherwise.
BootstrapKind parseBootstrapKind(const std::string& name);
const char* toString(BootstrapKind kind);

/// Table 1 defaults. Steps are environment steps, i.e. calls of DqnAgent::observe().
struct DqnConfig {
  int batch_size = 50;
  int replay_capacity = 100000;
  int target_update_every = 1000;   // steps between target <- online copies
  int learn_every = 4;              // steps between gradient updates
  int learning_starts = 500;        // no update before this many transitions are held (not in Table 1)
  double gamma = 0.9;
  /// Learning rate 0.0025 -> 0.00005, linear in the step count over lr_decay_steps. The paper
  /// does not give the horizon; 40 000 steps is about the length of its phi_simple run
  /// (36 000 iterations), after which the rate stays at the final value.
  double learning_rate_start = 0.0025;
  double learning_rate_end = 0.00005;
  std::int64_t lr_decay_steps = 40000;
  double epsilon_start = 1.0;
  double epsilon_end = 0.1;
  std::int64_t epsilon_decay_steps = 20000;
  /// Squared TD error by default (as the seed's TensorFlow homework code): its minimiser is the
  /// mean target. Huber with delta 1 behaves like an absolute error for the rare -10 of an
  /// item falling out (1-3% of grasps) and so learns nearly the median, which ignores them.
  LossKind loss = LossKind::Mse;
  double huber_delta = 1.0;
  bool double_dqn = false;          // argmax by the online net, value by the target net
  OptimizerConfig optimizer;        // Adam by default
  int hidden1 = 200;                // MLP sizes (§3.6.2)
  int hidden2 = 10;
  int max_items = 10;               // item slots of the features and of replay states
  int max_candidates = 16;          // candidates kept per next state in replay
  /// The unit lengths enter the features in (FeatureSpec::length_unit_m; 1 = metres). Not
  /// in Table 1. 2 cm puts z, depth and the centimetre differences between items at order 1
  /// (measured against metres on phi_simple, 60 000 steps, two training seeds: +0.02 to
  /// +0.04 mean return, within the noise).
  double feature_length_unit_m = 0.02;
  /// Prioritized replay (Schaul et al. 2016, proportional; not in the seed): slot i is drawn
  /// with probability p_i / sum p, p_i = (|TD error| + priority_epsilon)^priority_alpha from
  /// its last update (new slots: the largest p so far), and its gradient weighted by
  /// (N P(i))^-beta / the batch's largest such weight; beta linear from start to end over
  /// priority_beta_steps steps (1 removes the bias of the skewed draws); alpha in [0, 1].
  bool prioritized_replay = false;
  double priority_alpha = 0.6;
  double priority_beta_start = 0.4;
  double priority_beta_end = 1.0;
  std::int64_t priority_beta_steps = 40000;
  double priority_epsilon = 0.01;
  /// Initialise the first layer so that within each item slot the catalog_size item columns
  /// (z_i e_i in phi_simple/phi_stack, the one-hot id in phi_complete) start with the same
  /// weights: the initial network depends on the slots' heights, not on which item sits in
  /// them, and learns item differences from there (not in the seed).
  bool tied_slot_init = false;
  /// Independent networks (each its own initialisation, target network, optimizer and batch
  /// draws from the one replay); actions and targetMaxQ use their mean q. 1 = the seed's
  /// single network. Averaging removes much of what one network's q owes to its own
  /// initialisation and batches (not in the seed).
  int ensemble_size = 1;
  /// Training's behaviour: with probability ε a uniformly random candidate, else the networks'
  /// best (self) or the baseline rule's choice. Evaluation is always greedy over the networks.
  BehaviourKind behaviour = BehaviourKind::Self;
  /// Bootstrap behaviour needs a rule as behaviour (validate refuses it with self).
  BootstrapKind bootstrap = BootstrapKind::Max;
  /// Greedy choices maximise the members' mean q minus this many standard deviations of their
  /// q (an ensemble's disagreement: what the data says little about scores lower), not the mean
  /// alone. 0: the mean (the only choice with one network). Targets are not affected.
  double uncertainty_penalty = 0.0;

  LinearSchedule epsilonSchedule() const { return {epsilon_start, epsilon_end, epsilon_decay_steps}; }
  LinearSchedule learningRateSchedule() const { return {learning_rate_start, learning_rate_end, lr_decay_steps}; }
  LinearSchedule priorityBetaSchedule() const { return {priority_beta_start, priority_beta_end, priority_beta_steps}; }
  /// Throws std::invalid_argument naming the field and value when out of range.
  void validate() const;
};

}  // namespace deepbin
