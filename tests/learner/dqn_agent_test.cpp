// Tests of the DQN agent: schedules, ε-greedy/greedy choice, TD targets with the masked max
// over next candidates, learning a chain MDP with closed-form Q values, checkpoints (round
// trip, rejection of damaged files, kill -9 during a save), the learning-curve helper.
#include "learner/dqn_agent.hpp"

#include "learner/binary_io.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <filesystem>
#include <sstream>
#include <random>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

namespace deepbin {
namespace {

PileState oneItemState(int id, double z = 0.1) {
  PileState s;
  ItemPose p;
  p.item_id = id;
  p.position_m = Eigen::Vector3d(0.0, 0.0, z);
  s.items.push_back(p);
  return s;
}

ActionFeatures act(int id, double depth, double p) {
  ActionFeatures a;
  a.item_id = id;
  a.depth_m = depth;
  a.p_grasp = p;
  return a;
}

DqnConfig smallConfig() {
  DqnConfig c;
  c.replay_capacity = 2000;
  c.hidden1 = 32;
  c.hidden2 = 8;
  return c;
}

std::string tempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("deepbin_dqn_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

TEST(Schedule, LinearThenConstant) {
  const DqnConfig c;  // Table 1
  const LinearSchedule eps = c.epsilonSchedule();
  EXPECT_DOUBLE_EQ(eps.value(0), 1.0);
  EXPECT_DOUBLE_EQ(eps.value(10000), 0.55);
  EXPECT_DOUBLE_EQ(eps.value(20000), 0.1);
  EXPECT_DOUBLE_EQ(eps.value(1000000), 0.1);
  const LinearSchedule lr = c.learningRateSchedule();
  EXPECT_DOUBLE_EQ(lr.value(0), 0.0025);
  EXPECT_NEAR(lr.value(c.lr_decay_steps / 2), 0.5 * (0.0025 + 0.00005), 1e-15);
  EXPECT_DOUBLE_EQ(lr.value(c.lr_decay_steps), 0.00005);
  EXPECT_DOUBLE_EQ(lr.value(10 * c.lr_decay_steps), 0.00005);
  EXPECT_DOUBLE_EQ((LinearSchedule{1.0, 0.2, 0}).value(0), 0.2);
  EXPECT_EQ(c.batch_size, 50);
  EXPECT_EQ(c.replay_capacity, 100000);
  EXPECT_EQ(c.target_update_every, 1000);
  EXPECT_EQ(c.learn_every, 4);
  EXPECT_DOUBLE_EQ(c.gamma, 0.9);
}

TEST(Schedule, AgentFollowsItsStepCount) {
  DqnConfig c = smallConfig();
  c.epsilon_decay_steps = 100;
  c.lr_decay_steps = 200;
  c.learning_starts = 1000;  // no learning here
  DqnAgent agent(c, FeatureKind::Simple, ModelKind::Linear, 4, 1);
  Transition t;
  t.state = oneItemState(0);
  t.action = act(0, 0.0, 1.0);
  t.done = true;
  for (int i = 0; i < 50; ++i) agent.observe(t);
  EXPECT_EQ(agent.steps(), 50);
  EXPECT_DOUBLE_EQ(agent.epsilon(), 0.55);
  EXPECT_DOUBLE_EQ(agent.learningRate(), 0.0025 + 0.25 * (0.00005 - 0.0025));
  EXPECT_EQ(agent.updates(), 0);
  EXPECT_TRUE(std::isnan(agent.lastLoss()));
}

TEST(Dqn, ConfigIsValidated) {
  DqnConfig c;
  c.gamma = 1.5;
  EXPECT_THROW(DqnAgent(c, FeatureKind::Simple, ModelKind::Mlp, 4, 1), std::invalid_argument);
  c = DqnConfig{};
  c.batch_size = 0;
  EXPECT_THROW(DqnAgent(c, FeatureKind::Simple, ModelKind::Mlp, 4, 1), std::invalid_argument);
  EXPECT_THROW(DqnAgent(smallConfig(), FeatureKind::Simple, ModelKind::Mlp, 0, 1), std::invalid_argument);
}

TEST(Dqn, GreedyPicksTheLargestQAndExplorationIsUniform) {
  DqnAgent agent(smallConfig(), FeatureKind::Simple, ModelKind::Mlp, 6, 3);
  PileState s = oneItemState(0, 0.2);
  for (int id = 1; id < 4; ++id) s.items.push_back(oneItemState(id, 0.05 * id).items[0]);
  std::vector<ActionFeatures> candidates;
  for (int id = 0; id < 4; ++id) candidates.push_back(act(id, 0.01 * id, 0.2 * id));
  const std::vector<double> q = agent.qValues(s, candidates);
  const int best = static_cast<int>(std::max_element(q.begin(), q.end()) - q.begin());
  for (int i = 0; i < 20; ++i) EXPECT_EQ(agent.selectAction(s, candidates, false), best);
  // ε = 1 at step 0: every candidate about equally often.
  std::vector<int> counts(4, 0);
  for (int i = 0; i < 8000; ++i) ++counts[agent.selectAction(s, candidates, true)];
  for (int c : counts) EXPECT_NEAR(c, 2000, 200);
  EXPECT_THROW(agent.selectAction(s, {}, false), std::invalid_argument);
}

TEST(Dqn, TdTargetIsRewardPlusDiscountedMaskedMax) {
  DqnConfig c = smallConfig();
  c.learning_starts = 1000000;
  DqnAgent agent(c, FeatureKind::Complete, ModelKind::Mlp, 8, 4);
  PileState next;
  for (int id = 0; id < 5; ++id) next.items.push_back(oneItemState(id, 0.03 * (id + 1)).items[0]);
  std::vector<ActionFeatures> many;
  for (int id = 0; id < 5; ++id) many.push_back(act(id, 0.01, 0.1 + 0.15 * id));
  Transition t;
  t.state = next;
  t.state.items.push_back(oneItemState(7, 0.3).items[0]);
  t.action = act(7, 0.02, 0.5);
  t.reward = -0.75;
  t.next_state = next;
  t.next_candidates = many;
  agent.observe(t);  // slot 0: five candidates
  Transition fewer = t;
  fewer.next_candidates = {many[1], many[3]};
  agent.observe(fewer);  // slot 1: two of them
  Transition terminal = t;
  terminal.done = true;
  terminal.next_candidates.clear();
  agent.observe(terminal);  // slot 2
  // Perturb the online network so that the target network (still the initial copy) differs.
  agent.online().parameters().array() += 0.05f;
  const double max_all = agent.targetMaxQ(next, many);
  const double max_two = agent.targetMaxQ(next, {many[1], many[3]});
  std::vector<double> q_target;
  for (const ActionFeatures& a : many) q_target.push_back(agent.targetMaxQ(next, {a}));
  EXPECT_DOUBLE_EQ(max_all, *std::max_element(q_target.begin(), q_target.end()));
  EXPECT_DOUBLE_EQ(max_two, std::max(q_target[1], q_target[3]));
  const std::vector<double> targets = agent.tdTargets({0, 1, 2, 1});
  EXPECT_NEAR(targets[0], -0.75 + 0.9 * max_all, 1e-5);
  EXPECT_NEAR(targets[1], -0.75 + 0.9 * max_two, 1e-5);
  EXPECT_DOUBLE_EQ(targets[2], -0.75);
  EXPECT_NEAR(targets[3], targets[1], 1e-7);
  EXPECT_THROW(agent.tdTargets({3}), std::out_of_range);
  // A next candidate whose item is not in the next state is refused when observed.
  Transition bad = t;
  bad.next_candidates.push_back(act(6, 0.0, 0.5));
  EXPECT_THROW(agent.observe(bad), std::invalid_argument);
}

// Chain of N states (state k: one item with id k). "advance" (depth 0, p 1): reward 0 and
// state k + 1, or reward 1 and the end from the last state; "stop" (depth 0.05, p 0):
// reward 0.2 and the end. Optimal Q: Q(k, advance) = gamma^(N-1-k), Q(k, stop) = 0.2.
struct ChainResult {
  std::vector<double> q_advance, q_stop;
};

// What the small MDPs below learn with: an update every step from 200 transitions on, ε to 0.3
// over 3000 steps, the learning rate 0.003 -> 0.0005 over 8000.
DqnConfig chainConfig() {
  DqnConfig c = smallConfig();
  c.learn_every = 1;
  c.learning_starts = 200;
  c.target_update_every = 200;
  c.epsilon_decay_steps = 3000;
  c.epsilon_end = 0.3;
  c.learning_rate_start = 0.003;
  c.learning_rate_end = 0.0005;
  c.lr_decay_steps = 8000;
  return c;
}

ChainResult learnChain(FeatureKind features, std::uint64_t seed, bool prioritized = false) {
  const int n = 4;
  DqnConfig c = chainConfig();
  c.prioritized_replay = prioritized;
  c.priority_beta_steps = 10000;
  DqnAgent agent(c, features, ModelKind::Mlp, n, seed);
  auto candidates = [&](int k) { return std::vector<ActionFeatures>{act(k, 0.0, 1.0), act(k, 0.05, 0.0)}; };
  int k = 0;
  for (int step = 0; step < 10000; ++step) {
    const PileState s = oneItemState(k);
    const std::vector<ActionFeatures> cands = candidates(k);
    const int choice = agent.selectAction(s, cands, true);
    Transition t;
    t.state = s;
    t.action = cands[choice];
    if (choice == 1) {
      t.reward = 0.2;
      t.done = true;
    } else if (k == n - 1) {
      t.reward = 1.0;
      t.done = true;
    } else {
      t.next_state = oneItemState(k + 1);
      t.next_candidates = candidates(k + 1);
    }
    agent.observe(t);
    k = t.done ? 0 : k + 1;
  }
  ChainResult r;
  for (int s = 0; s < n; ++s) {
    const std::vector<double> q = agent.qValues(oneItemState(s), candidates(s));
    r.q_advance.push_back(q[0]);
    r.q_stop.push_back(q[1]);
  }
  return r;
}

TEST(Dqn, LearnsChainMdpQValuesSimpleFeatures) {
  const ChainResult r = learnChain(FeatureKind::Simple, 21);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r.q_advance[k], std::pow(0.9, 3 - k), 0.05) << "state " << k;
    EXPECT_NEAR(r.q_stop[k], 0.2, 0.05) << "state " << k;
  }
}

TEST(Dqn, LearnsChainMdpQValuesCompleteFeatures) {
  const ChainResult r = learnChain(FeatureKind::Complete, 22);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r.q_advance[k], std::pow(0.9, 3 - k), 0.05) << "state " << k;
    EXPECT_NEAR(r.q_stop[k], 0.2, 0.05) << "state " << k;
  }
}

TEST(Dqn, LearnsChainMdpQValuesStackFeatures) {
  const ChainResult r = learnChain(FeatureKind::Stack, 23);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r.q_advance[k], std::pow(0.9, 3 - k), 0.05) << "state " << k;
    EXPECT_NEAR(r.q_stop[k], 0.2, 0.05) << "state " << k;
  }
}

// A chain where pushing first is optimal, on phi_pile. State 0: item 0 at 10 cm from the
// centre, against a neighbour (item 1); its grasp (tilted 30 deg, p_g 0.5) succeeds with
// probability 0.5 (reward 1, the end) and otherwise ends the episode with nothing; a push
// towards the centre (reward 0) leads to state 1, where the item stands free at the centre and
// its top-down grasp always succeeds (reward 1). Optimal: Q(0, push) = 0.9 > Q(0, grasp) = 0.5,
// Q(1, grasp) = 1; the greedy policy pushes first.
void checkLearnsThatPushingFirstIsOptimal(FeatureKind kind) {
  DqnAgent agent(chainConfig(), kind, ModelKind::Mlp, 4, 31);
  auto state = [](int k) {
    PileState s;
    s.items.push_back(oneItemState(0, 0.03).items[0]);
    s.items.push_back(oneItemState(1, 0.03).items[0]);
    s.items[0].position_m.x() = k == 0 ? 0.10 : 0.0;
    s.items[1].position_m.x() = k == 0 ? 0.14 : 0.10;
    return s;
  };
  auto candidates = [](int k) {
    ActionFeatures grasp = act(0, 0.02, k == 0 ? 0.5 : 1.0);
    grasp.x_m = k == 0 ? 0.10 : 0.0;
    grasp.tilt_rad = k == 0 ? M_PI / 6.0 : 0.0;
    grasp.opening_m = 0.03;
    if (k == 1) return std::vector<ActionFeatures>{grasp};
    ActionFeatures push = act(0, 0.015, 0.0);
    push.x_m = 0.13;
    push.push = true;
    push.push_dx = -1.0;
    push.push_length_m = 0.05;
    return std::vector<ActionFeatures>{grasp, push};
  };
  std::mt19937_64 outcomes(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int k = 0;
  for (int step = 0; step < 10000; ++step) {
    const PileState s = state(k);
    const std::vector<ActionFeatures> cands = candidates(k);
    const int choice = agent.selectAction(s, cands, true);
    Transition t;
    t.state = s;
    t.action = cands[choice];
    if (cands[choice].push) {
      t.next_state = state(1);
      t.next_candidates = candidates(1);
    } else {
      t.reward = unit(outcomes) < cands[choice].p_grasp ? 1.0 : 0.0;
      t.done = true;
    }
    agent.observe(t);
    k = t.done ? 0 : 1;
  }
  const std::vector<double> q0 = agent.qValues(state(0), candidates(0));
  const std::vector<double> q1 = agent.qValues(state(1), candidates(1));
  EXPECT_NEAR(q0[0], 0.5, 0.1) << "grasp the blocked item";
  EXPECT_NEAR(q0[1], 0.9, 0.06) << "push it free first";
  EXPECT_NEAR(q1[0], 1.0, 0.06) << "grasp the freed item";
  EXPECT_EQ(agent.selectAction(state(0), candidates(0), false), 1);
}

TEST(Dqn, LearnsThatPushingFirstIsOptimal) { checkLearnsThatPushingFirstIsOptimal(FeatureKind::Pile); }
TEST(Dqn, LearnsThatPushingFirstIsOptimalLocalFeatures) { checkLearnsThatPushingFirstIsOptimal(FeatureKind::Local); }

// With prioritized replay the chain's Q values are still learned (the bias of the draws
// themselves is tested on a noisy grasp below: here every state has its own features and
// deterministic rewards, so any sampling would do).
TEST(Dqn, LearnsChainMdpQValuesWithPrioritizedReplay) {
  const ChainResult r = learnChain(FeatureKind::Simple, 24, true);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r.q_advance[k], std::pow(0.9, 3 - k), 0.05) << "state " << k;
    EXPECT_NEAR(r.q_stop[k], 0.2, 0.05) << "state " << k;
  }
}

// Tied init: q at the start depends on which slots hold which heights, not on the items' ids;
// the untied network does depend on them, and the two differ only in the tied columns.
TEST(Dqn, TiedSlotInitMakesTheStartingNetworkBlindToItemIds) {
  for (FeatureKind kind : {FeatureKind::Simple, FeatureKind::Complete, FeatureKind::Stack}) {
    for (ModelKind model : {ModelKind::Mlp, ModelKind::Linear}) {
      DqnConfig c = smallConfig();
      c.tied_slot_init = true;
      DqnAgent tied(c, kind, model, 12, 3);
      c.tied_slot_init = false;
      DqnAgent untied(c, kind, model, 12, 3);
      auto pile = [](int a, int b, int top) {
        PileState s;
        s.items = {oneItemState(a, 0.05).items[0], oneItemState(b, 0.09).items[0], oneItemState(top, 0.14).items[0]};
        return s;
      };
      const PileState one = pile(1, 4, 7), other = pile(9, 2, 11);  // other ids, same heights
      const std::vector<double> q1 = tied.qValues(one, {act(4, 0.02, 0.6), act(7, 0.01, 0.9)});
      const std::vector<double> q2 = tied.qValues(other, {act(2, 0.02, 0.6), act(11, 0.01, 0.9)});
      const std::string what = std::string(toString(kind)) + (model == ModelKind::Mlp ? " mlp" : " linear");
      for (int k = 0; k < 2; ++k) EXPECT_NEAR(q1[k], q2[k], 1e-5 * (1.0 + std::abs(q1[k]))) << what;
      const std::vector<double> u1 = untied.qValues(one, {act(4, 0.02, 0.6), act(7, 0.01, 0.9)});
      const std::vector<double> u2 = untied.qValues(other, {act(2, 0.02, 0.6), act(11, 0.01, 0.9)});
      EXPECT_GT(std::abs(u1[0] - u2[0]) + std::abs(u1[1] - u2[1]), 1e-4) << what;
      // Same draws otherwise: the parameters differ only in tied first-layer columns.
      const int rows = model == ModelKind::Mlp ? c.hidden1 : 1;
      const int slot_dim = tied.featureSpec().slotDim();
      const Eigen::VectorXf& pt = tied.online().parameters();
      const Eigen::VectorXf& pu = untied.online().parameters();
      for (Eigen::Index i = 0; i < pt.size(); ++i) {
        const Eigen::Index column = i / rows;
        const bool tied_column = i < static_cast<Eigen::Index>(rows) * tied.featureSpec().stateDim() && column % slot_dim != 0 &&
                                 column % slot_dim < 12;
        if (tied_column) continue;
        ASSERT_EQ(pt[i], pu[i]) << what << " parameter " << i;
      }
      EXPECT_EQ(tied.target().parameters(), pt) << what;
    }
  }
}

// One grasp, rewarded +1 ninety times and -10 ten times (terminal): its value is the mean,
// -0.1. Prioritized draws (alpha 1: in proportion to |q - r|) favour the -10s; with beta 1 the
// importance weights undo that and q settles at -0.1. With beta 0 (no correction) q settles
// where the drawn errors balance, 90 (1 - q)^2 = 10 (q + 10)^2, i.e. q = -1.75: so the test
// sees the weights at work.
double learnedValueOfANoisyGrasp(double beta) {
  DqnConfig c = smallConfig();
  c.prioritized_replay = true;
  c.priority_alpha = 1.0;
  c.priority_beta_start = beta;
  c.priority_beta_end = beta;
  c.learning_starts = 1000000;  // updates only when called
  c.learning_rate_start = 0.002;
  c.learning_rate_end = 0.002;
  DqnAgent agent(c, FeatureKind::Simple, ModelKind::Mlp, 3, 12);
  Transition t;
  t.state = oneItemState(1, 0.1);
  t.action = act(1, 0.01, 0.5);
  t.done = true;
  for (int i = 0; i < 100; ++i) {
    t.reward = i % 10 == 0 ? -10.0 : 1.0;
    agent.observe(t);
  }
  double mean = 0.0;
  for (int k = 0; k < 3000; ++k) {
    agent.learnOnce();
    if (k >= 2000) mean += agent.qValues(t.state, {t.action})[0] / 1000.0;
  }
  return mean;
}

TEST(PrioritizedReplay, ImportanceWeightsRemoveTheBiasOfTheDraws) {
  EXPECT_NEAR(learnedValueOfANoisyGrasp(1.0), -0.1, 0.3);
  EXPECT_NEAR(learnedValueOfANoisyGrasp(0.0), -1.75, 0.3);
}

TEST(PrioritizedReplay, ImportanceWeightsMatchHandComputedValues) {
  // 4 held, draw probabilities 0.5, 0.25, 0.125: N p = 2, 1, 0.5.
  std::vector<double> w = {0.5, 0.25, 0.125};
  toImportanceWeights(w, 4, 1.0);  // 1/2, 1, 2 over 2
  EXPECT_DOUBLE_EQ(w[0], 0.25);
  EXPECT_DOUBLE_EQ(w[1], 0.5);
  EXPECT_DOUBLE_EQ(w[2], 1.0);
  w = {0.5, 0.25, 0.125};
  toImportanceWeights(w, 4, 0.5);  // 2^-0.5, 1, 2^0.5 over 2^0.5
  EXPECT_DOUBLE_EQ(w[0], 0.5);
  EXPECT_DOUBLE_EQ(w[1], std::sqrt(0.5));
  EXPECT_DOUBLE_EQ(w[2], 1.0);
  w = {0.5, 0.25};
  toImportanceWeights(w, 4, 0.0);
  EXPECT_EQ(w, (std::vector<double>{1.0, 1.0}));
  w = {0.0};
  EXPECT_THROW(toImportanceWeights(w, 4, 1.0), std::invalid_argument);
}

// After an update every drawn slot's priority is (|q - TD target| + epsilon)^alpha with q and
// the target from before the update; undrawn slots keep theirs. Of six identical grasps, one
// fell (-10): no network can fit it apart from the others, so it keeps the largest priority.
TEST(PrioritizedReplay, UpdatesSetPrioritiesFromTheTdErrors) {
  DqnConfig c = smallConfig();
  c.prioritized_replay = true;
  c.learning_starts = 1000000;  // updates only when called
  c.batch_size = 4;
  c.priority_alpha = 0.6;
  c.priority_epsilon = 0.01;
  DqnAgent agent(c, FeatureKind::Simple, ModelKind::Mlp, 6, 9);
  std::vector<Transition> added;
  for (int i = 0; i < 6; ++i) {
    Transition t;
    t.state = oneItemState(2, 0.08);
    t.action = act(2, 0.01, 0.5);
    t.reward = i == 3 ? -10.0 : 1.0;
    t.done = true;
    agent.observe(t);
    added.push_back(t);
  }
  std::vector<double> error(6);
  const std::vector<double> targets = agent.tdTargets({0, 1, 2, 3, 4, 5});
  for (int slot = 0; slot < 6; ++slot) {
    EXPECT_EQ(agent.replay().priority(slot), 1.0);
    error[slot] = agent.qValues(added[slot].state, {added[slot].action})[0] - targets[slot];
  }
  agent.learnOnce();
  int changed = 0;
  for (int slot = 0; slot < 6; ++slot) {
    const double p = agent.replay().priority(slot);
    if (p == 1.0) continue;  // not drawn
    ++changed;
    EXPECT_NEAR(p, std::pow(std::abs(error[slot]) + 0.01, 0.6), 1e-4) << "slot " << slot;
  }
  EXPECT_GE(changed, 1);
  for (int k = 0; k < 200; ++k) agent.learnOnce();
  for (int slot = 0; slot < 6; ++slot) {
    if (slot == 3) continue;
    EXPECT_GT(agent.replay().priority(3), agent.replay().priority(slot)) << "slot " << slot;
  }
}

// A few steps of a random 3-item environment, so the agent has replay, updates and moments.
void drive(DqnAgent& agent, int steps, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto state = [&](int first) {
    PileState s;
    for (int i = 0; i < 3; ++i) s.items.push_back(oneItemState((first + i) % agent.catalogSize(), 0.05 + 0.1 * u(rng)).items[0]);
    return s;
  };
  auto cands = [&](const PileState& s) {
    std::vector<ActionFeatures> out;
    for (const ItemPose& p : s.items) out.push_back(act(p.item_id, 0.04 * u(rng), u(rng)));
    if (agent.featureKind() == FeatureKind::Pile) {  // and a push of the first item, tilted grasps
      ActionFeatures push = act(s.items[0].item_id, 0.03, 0.0);
      push.push = true;
      push.push_dx = 0.6;
      push.push_dy = -0.8;
      push.push_length_m = 0.05;
      out.push_back(push);
      for (std::size_t k = 0; k + 1 < out.size(); ++k) out[k].tilt_rad = 0.4 * u(rng);
    }
    return out;
  };
  for (int i = 0; i < steps; ++i) {
    Transition t;
    t.state = state(i);
    const auto c = cands(t.state);
    t.action = c[agent.selectAction(t.state, c, true)];
    t.reward = u(rng) - 0.5;
    t.done = i % 7 == 6;
    if (!t.done) {
      t.next_state = state(i + 1);
      t.next_candidates = cands(t.next_state);
    }
    agent.observe(t);
  }
}

// An ensemble acts on the mean q of its members; each member starts from its own draw (member
// 0 being the single network of the same seed), learns from its own batches, and has its own
// target network.
// Greedy choices with an uncertainty penalty maximise mean - penalty * sd over the members'
// q (population sd), computed here from each member's own q; penalty 0 is the mean exactly.
TEST(Dqn, UncertaintyPenaltyScoresTheMeanMinusTheMembersSpread) {
  DqnConfig c = smallConfig();
  c.ensemble_size = 4;
  DqnAgent agent(c, FeatureKind::Simple, ModelKind::Mlp, 9, 21);
  drive(agent, 300, 3);  // members differ by initialisation and batches
  PileState s;
  for (int id : {1, 3, 4, 8}) s.items.push_back(oneItemState(id, 0.02 * id).items[0]);
  std::vector<ActionFeatures> cands;
  for (int id : {1, 3, 4, 8}) cands.push_back(act(id, 0.005 * id, 0.1 * id));
  EXPECT_EQ(agent.actionScores(s, cands), agent.qValues(s, cands));
  FeatureBuilder builder(agent.featureSpec());
  const FeatureBatch batch = builder.build(s, cands);
  std::vector<std::vector<double>> member(4);
  for (int k = 0; k < 4; ++k) {
    Eigen::VectorXf q;
    agent.online(k).evaluate(batch, q);
    member[k].assign(q.data(), q.data() + q.size());
  }
  bool choice_changes = false;
  const int mean_choice = agent.selectAction(s, cands, false);
  for (const double penalty : {0.5, 3.0, 40.0}) {
    agent.setUncertaintyPenalty(penalty);
    const std::vector<double> score = agent.actionScores(s, cands);
    ASSERT_EQ(score.size(), cands.size());
    std::vector<double> expected(cands.size());
    for (std::size_t i = 0; i < cands.size(); ++i) {
      double mean = 0.0, var = 0.0;
      for (int k = 0; k < 4; ++k) mean += member[k][i] / 4.0;
      for (int k = 0; k < 4; ++k) var += (member[k][i] - mean) * (member[k][i] - mean) / 4.0;
      expected[i] = mean - penalty * std::sqrt(var);
      EXPECT_NEAR(score[i], expected[i], 1e-5 * (1.0 + std::abs(expected[i]))) << penalty << " " << i;
    }
    const int best = static_cast<int>(std::max_element(expected.begin(), expected.end()) - expected.begin());
    EXPECT_EQ(agent.selectAction(s, cands, false), best) << penalty;
    choice_changes |= best != mean_choice;
  }
  EXPECT_TRUE(choice_changes);  // (a large penalty picks the members' agreed candidate)
  EXPECT_THROW(agent.setUncertaintyPenalty(-1.0), std::invalid_argument);
  EXPECT_EQ(agent.config().uncertainty_penalty, 40.0);  // unchanged by the refused value
}

TEST(Dqn, EnsembleActsOnTheMeanQOfIndependentMembers) {
  DqnConfig c = smallConfig();
  c.learning_starts = 20;
  c.target_update_every = 30;
  c.ensemble_size = 3;
  DqnAgent ensemble(c, FeatureKind::Simple, ModelKind::Mlp, 9, 6);
  c.ensemble_size = 1;
  DqnAgent single(c, FeatureKind::Simple, ModelKind::Mlp, 9, 6);
  EXPECT_EQ(ensemble.online(0).parameters(), single.online().parameters());
  EXPECT_NE(ensemble.online(1).parameters(), ensemble.online(0).parameters());
  EXPECT_NE(ensemble.online(2).parameters(), ensemble.online(1).parameters());
  EXPECT_THROW(ensemble.online(3), std::out_of_range);
  drive(ensemble, 100, 3);
  ASSERT_GT(ensemble.updates(), 10);
  PileState s;
  for (int id : {1, 4, 8}) s.items.push_back(oneItemState(id, 0.02 * id).items[0]);
  const std::vector<ActionFeatures> cands = {act(1, 0.01, 0.4), act(4, 0.02, 0.8), act(8, 0.0, 0.6)};
  const FeatureBatch batch = FeatureBuilder(ensemble.featureSpec()).build(s, cands);
  std::vector<Eigen::VectorXf> member_q(3), member_target(3);
  for (int k = 0; k < 3; ++k) {
    ensemble.online(k).evaluate(batch, member_q[k]);
    ensemble.target(k).evaluate(batch, member_target[k]);
  }
  const std::vector<double> q = ensemble.qValues(s, cands);
  double best_target = -1e30;
  for (int j = 0; j < 3; ++j) {
    const double mean = (member_q[0][j] + member_q[1][j] + member_q[2][j]) / 3.0;
    EXPECT_NEAR(q[j], mean, 1e-5) << "candidate " << j;
    best_target = std::max(best_target, (member_target[0][j] + member_target[1][j] + member_target[2][j]) / 3.0);
  }
  EXPECT_NEAR(ensemble.targetMaxQ(s, cands), best_target, 1e-5);
  Eigen::VectorXf batched;
  ensemble.onlineQ(batch, batched);
  for (int j = 0; j < 3; ++j) EXPECT_FLOAT_EQ(batched[j], static_cast<float>(q[j]));
  EXPECT_EQ(ensemble.selectAction(s, cands, false), static_cast<int>(std::max_element(q.begin(), q.end()) - q.begin()));
  // Every member learned (moved from its start), and they still differ.
  c.ensemble_size = 3;
  DqnAgent start(c, FeatureKind::Simple, ModelKind::Mlp, 9, 6);
  for (int k = 0; k < 3; ++k) EXPECT_NE(ensemble.online(k).parameters(), start.online(k).parameters()) << "member " << k;
  EXPECT_NE(ensemble.online(1).parameters(), ensemble.online(0).parameters());
  // Each member's TD targets come from its own target network.
  const std::vector<double> t0 = ensemble.tdTargets({0, 1, 2}, 0), t1 = ensemble.tdTargets({0, 1, 2}, 1);
  EXPECT_NE(t0, t1);
  EXPECT_THROW(ensemble.tdTargets({0}, 3), std::out_of_range);
}

void checkRoundTripContinuesBitIdentically(FeatureKind features, bool prioritized = false, int ensemble = 1) {
  DqnConfig c = smallConfig();
  c.prioritized_replay = prioritized;
  c.ensemble_size = ensemble;
  c.learning_starts = 60;
  c.target_update_every = 40;
  DqnAgent agent(c, features, ModelKind::Mlp, 9, 5);
  drive(agent, 300, 1);
  ASSERT_GT(agent.updates(), 10);
  const std::string path = tempPath("rt.ckpt"), replay_path = tempPath("rt.replay");
  agent.saveCheckpoint(path);
  agent.saveReplay(replay_path);
  DqnAgent loaded = DqnAgent::loadCheckpoint(path, 9);
  loaded.loadReplay(replay_path);
  EXPECT_EQ(loaded.steps(), agent.steps());
  EXPECT_EQ(loaded.updates(), agent.updates());
  EXPECT_EQ(loaded.featureKind(), features);
  EXPECT_EQ(loaded.modelKind(), ModelKind::Mlp);
  EXPECT_EQ(loaded.config().hidden1, 32);
  EXPECT_DOUBLE_EQ(loaded.epsilon(), agent.epsilon());
  EXPECT_DOUBLE_EQ(loaded.learningRate(), agent.learningRate());
  EXPECT_EQ(loaded.online().parameters(), agent.online().parameters());
  EXPECT_EQ(loaded.target().parameters(), agent.target().parameters());
  EXPECT_NE(loaded.online().parameters(), loaded.target().parameters());
  // Same generators, optimizer moments and replay: the next 100 steps are identical.
  drive(agent, 100, 2);
  drive(loaded, 100, 2);
  EXPECT_EQ(loaded.online().parameters(), agent.online().parameters());
  EXPECT_EQ(loaded.lastLoss(), agent.lastLoss());
  EXPECT_EQ(loaded.config().prioritized_replay, prioritized);
  ASSERT_EQ(loaded.ensembleSize(), ensemble);
  for (int k = 0; k < ensemble; ++k) {
    EXPECT_EQ(loaded.online(k).parameters(), agent.online(k).parameters()) << "member " << k;
    EXPECT_EQ(loaded.target(k).parameters(), agent.target(k).parameters()) << "member " << k;
  }
  if (prioritized) {
    for (int slot = 0; slot < agent.replay().size(); ++slot) EXPECT_EQ(loaded.replay().priority(slot), agent.replay().priority(slot));
  }
  std::filesystem::remove(path);
  std::filesystem::remove(replay_path);
}

TEST(Checkpoint, RoundTripContinuesBitIdentically) { checkRoundTripContinuesBitIdentically(FeatureKind::Simple); }
TEST(Checkpoint, RoundTripOfStackFeatures) { checkRoundTripContinuesBitIdentically(FeatureKind::Stack); }
TEST(Checkpoint, RoundTripOfPileFeaturesWithPushes) { checkRoundTripContinuesBitIdentically(FeatureKind::Pile); }
TEST(Checkpoint, RoundTripOfLocalFeatures) { checkRoundTripContinuesBitIdentically(FeatureKind::Local); }
TEST(Checkpoint, RoundTripWithPrioritizedReplay) { checkRoundTripContinuesBitIdentically(FeatureKind::Simple, true); }
TEST(Checkpoint, RoundTripOfAnEnsemble) { checkRoundTripContinuesBitIdentically(FeatureKind::Simple, false, 3); }

// The features' length unit travels with the checkpoint; a version-1 file (written before the
// unit existed, lengths in metres) still loads, as metres, with the same networks.
TEST(Checkpoint, LengthUnitIsKeptAndVersionOneFilesLoadAsMetres) {
  DqnConfig c = smallConfig();
  c.feature_length_unit_m = 0.0123;
  c.behaviour = BehaviourKind::GreedyHighest;
  c.bootstrap = BootstrapKind::Behaviour;
  c.uncertainty_penalty = 0.75;
  DqnAgent agent(c, FeatureKind::Simple, ModelKind::Mlp, 9, 4);
  drive(agent, 120, 1);
  const std::string path = tempPath("unit.ckpt"), old_path = tempPath("unit_v1.ckpt");
  agent.saveCheckpoint(path);
  DqnAgent loaded = DqnAgent::loadCheckpoint(path, 9);
  EXPECT_EQ(loaded.config().feature_length_unit_m, 0.0123);
  EXPECT_EQ(loaded.config().behaviour, BehaviourKind::GreedyHighest);
  EXPECT_EQ(loaded.config().bootstrap, BootstrapKind::Behaviour);
  EXPECT_EQ(loaded.config().uncertainty_penalty, 0.75);
  PileState s;
  for (int id : {2, 5, 7}) s.items.push_back(oneItemState(id, 0.03 * id).items[0]);
  const std::vector<ActionFeatures> c3 = {act(2, 0.01, 0.5), act(5, 0.02, 0.9), act(7, 0.03, 0.2)};
  EXPECT_EQ(loaded.qValues(s, c3), agent.qValues(s, c3));

  // Version 3 = version 4 without the behaviour and bootstrap kinds and the uncertainty
  // penalty (two int32 and a double after the ensemble size); version 2 = version 3 without the prioritized-replay, tied-init and
  // ensemble fields (the config's last: a flag byte, alpha, beta start and end, beta steps,
  // epsilon, a flag byte, an int32 = 46 bytes); version 1 = version 2 without the unit (the
  // field before them).
  static const char magic[8] = {'D', 'B', 'D', 'Q', 'N', 'C', 'K', '\0'};
  std::uint32_t version = 0;
  std::string payload = readContainerFile(path, magic, 1, 4, &version);
  EXPECT_EQ(version, 4u);
  const double unit = 0.0123;
  const std::string unit_bytes(reinterpret_cast<const char*>(&unit), sizeof unit);
  const std::size_t at = payload.find(unit_bytes);
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(payload.find(unit_bytes, at + 1), std::string::npos);
  const double alpha = c.priority_alpha;
  ASSERT_EQ(payload.substr(at + sizeof unit + 1, sizeof alpha), std::string(reinterpret_cast<const char*>(&alpha), sizeof alpha));
  const std::int32_t kinds[2] = {static_cast<std::int32_t>(BehaviourKind::GreedyHighest),
                                 static_cast<std::int32_t>(BootstrapKind::Behaviour)};
  ASSERT_EQ(payload.substr(at + sizeof unit + 46, sizeof kinds), std::string(reinterpret_cast<const char*>(kinds), sizeof kinds));
  const double penalty = 0.75;
  ASSERT_EQ(payload.substr(at + sizeof unit + 46 + sizeof kinds, sizeof penalty),
            std::string(reinterpret_cast<const char*>(&penalty), sizeof penalty));
  payload.erase(at + sizeof unit + 46, sizeof kinds + sizeof penalty);
  writeContainerFile(old_path, magic, 3, payload);
  DqnAgent v3 = DqnAgent::loadCheckpoint(old_path, 9);
  EXPECT_EQ(v3.config().behaviour, BehaviourKind::Self);  // before version 4: the seed's DQN
  EXPECT_EQ(v3.config().bootstrap, BootstrapKind::Max);
  EXPECT_EQ(v3.config().uncertainty_penalty, 0.0);
  EXPECT_EQ(v3.config().ensemble_size, c.ensemble_size);
  EXPECT_EQ(v3.online().parameters(), agent.online().parameters());
  payload.erase(at + sizeof unit, 46);
  writeContainerFile(old_path, magic, 2, payload);
  DqnAgent v2 = DqnAgent::loadCheckpoint(old_path, 9);
  EXPECT_EQ(v2.config().feature_length_unit_m, 0.0123);
  EXPECT_FALSE(v2.config().prioritized_replay);
  EXPECT_FALSE(v2.config().tied_slot_init);
  EXPECT_EQ(v2.config().ensemble_size, 1);
  EXPECT_EQ(v2.online().parameters(), agent.online().parameters());
  payload.erase(at, sizeof unit);
  writeContainerFile(old_path, magic, 1, payload);
  DqnAgent old = DqnAgent::loadCheckpoint(old_path, 9);
  EXPECT_EQ(old.config().feature_length_unit_m, 1.0);
  EXPECT_EQ(old.online().parameters(), agent.online().parameters());
  EXPECT_EQ(old.steps(), agent.steps());
  // A version this program does not know is refused, naming the versions it reads.
  writeContainerFile(old_path, magic, 5, payload);
  try {
    DqnAgent::loadCheckpoint(old_path, 9);
    ADD_FAILURE() << "version 5 accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("versions 1 to 4"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  std::filesystem::remove(old_path);
}

std::string expectCheckpointError(const std::string& path, int catalog = -1) {
  try {
    DqnAgent::loadCheckpoint(path, catalog);
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "checkpoint accepted: " << path;
  return "";
}

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void writeAll(const std::string& path, const std::string& data) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << data;
}

TEST(Checkpoint, DamagedFilesAreRejectedWithTheReason) {
  DqnAgent agent(smallConfig(), FeatureKind::Complete, ModelKind::Linear, 5, 6);
  const std::string good = tempPath("good.ckpt"), bad = tempPath("bad.ckpt");
  agent.saveCheckpoint(good);
  const std::string bytes = readAll(good);
  writeAll(bad, bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(expectCheckpointError(bad).find("truncated"), std::string::npos);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  writeAll(bad, flipped);
  EXPECT_NE(expectCheckpointError(bad).find("checksum"), std::string::npos);
  std::string magic = bytes;
  magic[0] = 'X';
  writeAll(bad, magic);
  EXPECT_NE(expectCheckpointError(bad).find("magic"), std::string::npos);
  std::string version = bytes;
  version[8] = 99;
  writeAll(bad, version);
  EXPECT_NE(expectCheckpointError(bad).find("version"), std::string::npos);
  EXPECT_NE(expectCheckpointError(good, 96).find("catalog"), std::string::npos);
  EXPECT_NE(expectCheckpointError(tempPath("missing.ckpt")).find("cannot open"), std::string::npos);
  // The good file is untouched by all of this.
  EXPECT_EQ(DqnAgent::loadCheckpoint(good, 5).online().parameters(), agent.online().parameters());
  std::filesystem::remove(good);
  std::filesystem::remove(bad);
}

TEST(Checkpoint, KillDuringSaveLeavesACompleteCheckpoint) {
  DqnConfig c = smallConfig();
  c.hidden1 = 200;
  c.hidden2 = 10;  // ~1 MB of parameters: a save takes long enough to be interrupted
  DqnAgent first(c, FeatureKind::Simple, ModelKind::Mlp, 96, 7);
  DqnAgent second(c, FeatureKind::Simple, ModelKind::Mlp, 96, 8);
  const std::string path = tempPath("kill.ckpt");
  first.saveCheckpoint(path);
  for (int round = 0; round < 6; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (;;) (round % 2 ? first : second).saveCheckpoint(path);  // until killed
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(15 + 13 * round));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    const DqnAgent loaded = DqnAgent::loadCheckpoint(path, 96);
    const Eigen::VectorXf& p = const_cast<DqnAgent&>(loaded).online().parameters();
    EXPECT_TRUE(p == first.online().parameters() || p == second.online().parameters()) << "round " << round;
  }
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::temp_directory_path())) {
    if (entry.path().string().rfind(path + ".tmp-", 0) == 0) std::filesystem::remove(entry.path());
  }
  std::filesystem::remove(path);
}

TEST(LearningCurve, RunningAverageOverTheWindow) {
  LearningCurve curve(3);
  EXPECT_TRUE(std::isnan(curve.runningAverage()));
  EXPECT_DOUBLE_EQ(curve.addEpisode(10, 3.0), 3.0);
  EXPECT_DOUBLE_EQ(curve.addEpisode(20, 6.0), 4.5);
  EXPECT_DOUBLE_EQ(curve.addEpisode(30, 0.0), 3.0);
  EXPECT_DOUBLE_EQ(curve.addEpisode(40, -3.0), 1.0);  // 6, 0, -3
  ASSERT_EQ(curve.rows().size(), 4u);
  EXPECT_EQ(curve.rows()[3].step, 40);
  EXPECT_EQ(LearningCurve().window(), 250);
  const std::string path = tempPath("curve.csv");
  curve.writeCsv(path);
  const std::string csv = readAll(path);
  EXPECT_EQ(csv.rfind("episode,step,return,running_average,epsilon,loss\n", 0), 0u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);
  std::filesystem::remove(path);
  EXPECT_THROW(LearningCurve(0), std::invalid_argument);
}


TEST(LearningCurve, WrittenInPiecesEqualsWrittenAtOnceAndStaysBounded) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("deepbin_curve_pieces_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  LearningCurve whole(250, 1u << 30);
  LearningCurve pieces(250, 100);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> ret(1.0, 2.0);
  for (int e = 0; e < 10000; ++e) {
    const double r = ret(rng);
    EXPECT_EQ(whole.addEpisode(10 * e, r, 0.5, 0.25), pieces.addEpisode(10 * e, r, 0.5, 0.25));
    if (e % 337 == 0) pieces.writeCsv(dir / "pieces.csv");
    EXPECT_LE(pieces.rows().size(), 100u + 337u) << "rows written already are not held beyond the kept few";
  }
  pieces.writeCsv(dir / "pieces.csv");
  whole.writeCsv(dir / "whole.csv");
  EXPECT_EQ(pieces.episodes(), 10000);
  EXPECT_EQ(pieces.rows().size(), 100u);
  EXPECT_EQ(pieces.rows().back().episode, 9999);
  auto text = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  EXPECT_EQ(text(dir / "pieces.csv"), text(dir / "whole.csv"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace deepbin
