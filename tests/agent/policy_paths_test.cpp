// The one Policy interface on both paths: the agent process's AgentCoordinator (fed states and
// planned candidates as the LCM messages bring them) and the in-process rollouts (a Policy
// with episodePolicyRng of the pile seed, as EpisodeRunner::run chooses; and EpisodeRunner::run
// itself) make the same choices for the same seed and candidates, policy by policy.
#include "agent/agent_coordinator.hpp"
#include "common/hashing.hpp"
#include "graspdb/grasp_database.hpp"
#include "rollout/episode_runner.hpp"
#include "rollout/rollout_fixture.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace deepbin::agent {
namespace {

using namespace std::chrono_literals;

constexpr std::uint64_t kBaseSeed = 41;
constexpr int kWorker = 2;  // the pile seed mixes the worker id in

// Constructed episodes: step s has 6 - s items and, from the planner, 1 + (s * 5 + e) % 6
// grasps on distinct items (their p_grasp and heights vary, so every baseline's rule matters).
PileState constructedState(std::int64_t episode, int step) {
  PileState state;
  state.episode_id = episode;
  state.step_index = step;
  for (int i = 0; i < 6 - step; ++i) {
    ItemPose pose;
    pose.item_id = (i * 7 + static_cast<int>(episode)) % 12;
    pose.position_m = Eigen::Vector3d(0.01 * i, -0.01 * i, 0.02 + 0.013 * ((i * 5 + step) % 7));
    state.items.push_back(pose);
  }
  return state;
}

std::vector<PlannedCandidate> constructedCandidates(const PileState& state) {
  std::vector<PlannedCandidate> out;
  const int count = std::min<int>(1 + static_cast<int>((state.step_index * 5 + state.episode_id) % 6),
                                  static_cast<int>(state.items.size()));
  for (int k = 0; k < count; ++k) {
    PlannedCandidate c;
    c.grasp.kind = GraspAction::Kind::Grasp;
    c.grasp.item_id = state.items[static_cast<std::size_t>(k)].item_id;
    c.grasp.x_m = state.items[static_cast<std::size_t>(k)].position_m.x();
    c.grasp.depth_m = 0.01 * k;
    c.grasp.p_grasp = 0.3 + 0.11 * ((k * 3 + state.step_index) % 6);
    c.grasp_index = 100 + k;
    out.push_back(c);
  }
  return out;
}

constexpr int kEpisodes = 6, kSteps = 5;

// The agent process's coordinator as worker kWorker of a run seeded kBaseSeed sees it, on a
// hand-moved clock, with the actions it sends captured.
AgentOptions agentOptions(const std::string& policy, int episodes) {
  AgentOptions options;
  options.policy = policy;
  options.worker_id = kWorker;
  options.seed = kBaseSeed;
  options.episodes = episodes;
  options.out_dir = (std::filesystem::temp_directory_path() / "deepbin_policy_paths_unused").string();
  return options;
}

struct AgentUnderTest {
  AgentUnderTest(std::unique_ptr<Policy> policy, const std::string& name, int episodes)
      : coordinator(agentOptions(name, episodes), "memq://", std::move(policy),
                    [this](int, const PendingAction& a) { sent.push_back(a); }, nullptr, 0, [this] { return now; }) {
    coordinator.start();
  }
  std::vector<PendingAction> sent;
  Clock::time_point now = Clock::time_point{} + 100s;
  AgentCoordinator coordinator;
};

// The in-process way: one generator per episode from the pile seed, a choice per step.
std::vector<int> inProcessChoices(Policy& policy, std::uint64_t pile_seed) {
  std::vector<int> choices;
  for (std::int64_t e = 0; e < kEpisodes; ++e) {
    std::mt19937_64 rng = episodePolicyRng(pile_seed, e);
    for (int s = 0; s < kSteps; ++s) {
      const PileState state = constructedState(e, s);
      const std::vector<GraspAction> candidates =
          policy.needsPlanner() ? policyCandidates(policy, state, constructedCandidates(state)) : oracleCandidates(state);
      const int index = policy.choose(state, candidates, rng);
      choices.push_back(index < 0 ? -1 : candidates[static_cast<std::size_t>(index)].item_id);
    }
  }
  return choices;
}

// The agent process's way: the coordinator fed the same states and candidates as worker
// kWorker of a run seeded kBaseSeed; the chosen item of every action it sends.
std::vector<int> agentChoices(std::unique_ptr<Policy> policy, const std::string& name) {
  const bool planned = policy->needsPlanner();
  AgentUnderTest agent(std::move(policy), name, kEpisodes);
  AgentCoordinator& coordinator = agent.coordinator;
  std::vector<PendingAction>& sent = agent.sent;
  Clock::time_point& now = agent.now;
  std::vector<int> choices;
  for (std::int64_t e = 0; e < kEpisodes; ++e) {
    for (int s = 0; s < kSteps; ++s) {
      const PileState state = constructedState(e, s);
      coordinator.onPileState(kWorker, 0, state);
      if (planned) coordinator.onCandidates(kWorker, {e, s}, constructedCandidates(state));
      EXPECT_EQ(coordinator.tick(), std::nullopt);
      if (sent.empty() || sent.back().key != StepKey{e, s}) {
        ADD_FAILURE() << name << ": no action for episode " << e << " step " << s;
        return choices;
      }
      choices.push_back(sent.back().action.item_id);
      StepResult result;
      result.action_kind = sent.back().action.kind;
      result.done = s + 1 == kSteps;
      result.termination = result.done ? Termination::CrateEmpty : Termination::NotDone;
      coordinator.onStepResult(kWorker, {e, s}, result);
      EXPECT_EQ(coordinator.tick(), std::nullopt);
      now += 10ms;
    }
  }
  return choices;
}

TEST(PolicyPaths, SameSeedAndCandidatesSameChoicesOnBothPaths) {
  const std::uint64_t pile_seed = workerPileSeed(kBaseSeed, kWorker);
  for (const std::string name : {"random", "greedy", "greedy_highest", "lowest", "highest"}) {
    const std::unique_ptr<Policy> in_process = makeNonLearningPolicy(name);
    const std::vector<int> expected = inProcessChoices(*in_process, pile_seed);
    ASSERT_EQ(expected.size(), static_cast<std::size_t>(kEpisodes * kSteps));
    EXPECT_EQ(agentChoices(makeNonLearningPolicy(name), name), expected) << name;
    if (name == "random") {
      // The draws matter: another pile seed (another worker) draws otherwise.
      const std::unique_ptr<Policy> other = makeNonLearningPolicy(name);
      EXPECT_NE(inProcessChoices(*other, workerPileSeed(kBaseSeed, kWorker + 1)), expected);
    }
  }
  DqnConfig config;
  config.hidden1 = 16;
  config.hidden2 = 4;
  DqnAgent dqn(config, FeatureKind::Simple, ModelKind::Mlp, 12, 9);
  DqnPolicy greedy_dqn(dqn, /*explore=*/false, 1);
  const std::vector<int> expected = inProcessChoices(greedy_dqn, pile_seed);
  EXPECT_EQ(agentChoices(std::make_unique<DqnPolicy>(dqn, /*explore=*/false, 2), "dqn"), expected);
  EXPECT_GT(std::set<int>(expected.begin(), expected.end()).size(), 2u);  // a choice that depends on the state
}


// Whole episodes: EpisodeRunner::run against a BinPickingSession whose every choice the
// coordinator makes, on the same pile seed and episode: the same choices give the same
// episode, bit for bit.
bool sameAction(const GraspAction& a, const GraspAction& b) {
  return a.kind == b.kind && a.item_id == b.item_id && a.x_m == b.x_m && a.y_m == b.y_m &&
         a.theta_rad == b.theta_rad && a.depth_m == b.depth_m && a.push_direction == b.push_direction;
}

EpisodeRecord agentDrivenEpisode(const RolloutSetup& setup, std::unique_ptr<Policy> policy, const std::string& name,
                                 std::int64_t episode, std::vector<int>& candidates_per_step) {
  const bool planned = policy->needsPlanner();
  AgentUnderTest agent(std::move(policy), name, 1);
  AgentCoordinator& coordinator = agent.coordinator;
  std::vector<PendingAction>& sent = agent.sent;
  Clock::time_point& now = agent.now;
  BinPickingSession session(setup);
  session.reset(workerPileSeed(kBaseSeed, kWorker), episode,
                planned ? CandidateSource::Planner : CandidateSource::Oracle);
  while (!session.done()) {
    const PileState state = session.state();
    const StepKey key{state.episode_id, state.step_index};
    coordinator.onPileState(kWorker, 0, state);
    if (planned) {
      std::vector<PlannedCandidate> candidates;
      for (const Candidate& c : session.candidates()) candidates.push_back({c.action, c.grasp_index});
      coordinator.onCandidates(kWorker, key, candidates);
    }
    EXPECT_EQ(coordinator.tick(), std::nullopt);
    if (sent.empty() || sent.back().key != key) {
      ADD_FAILURE() << name << ": no action for step " << state.step_index;
      break;
    }
    int index = -1;
    for (std::size_t i = 0; i < session.candidates().size() && index < 0; ++i) {
      if (sameAction(session.candidates()[i].action, sent.back().action)) index = static_cast<int>(i);
    }
    EXPECT_TRUE(index >= 0 || sent.back().action.kind == GraspAction::Kind::NoCandidate) << name;
    coordinator.onStepResult(kWorker, key, session.step(index));
    EXPECT_EQ(coordinator.tick(), std::nullopt);
    now += 10ms;
  }
  candidates_per_step = session.candidatesPerStep();
  return session.record(0.0);
}

TEST(PolicyPaths, AgentDrivenEpisodesEqualInProcessEpisodes) {
  const testing::RolloutFixture& fixture = testing::rolloutFixture();
  const std::filesystem::path checkpoint =
      std::filesystem::temp_directory_path() / ("deepbin_policy_paths_" + std::to_string(::getpid()) + ".ckpt");
  DqnConfig config;
  config.hidden1 = 16;
  config.hidden2 = 4;
  DqnAgent(config, FeatureKind::Simple, ModelKind::Mlp, static_cast<int>(fixture.catalog.items.size()), 5)
      .saveCheckpoint(checkpoint.string());
  DqnAgent dqn = DqnAgent::loadCheckpoint(checkpoint.string());
  EpisodeRunner runner(fixture.setup);
  const std::uint64_t pile_seed = workerPileSeed(kBaseSeed, kWorker);
  for (const std::string name : {"random", "greedy", "greedy_highest", "lowest", "highest", "dqn"}) {
    const RolloutPolicy rollout = parseRolloutPolicy(name, name == "dqn" ? checkpoint.string() : "");
    for (std::int64_t episode = 0; episode < 2; ++episode) {
      const RolloutEpisode expected = runner.run(rollout, pile_seed, episode);
      std::unique_ptr<Policy> policy = name == "dqn" ? std::make_unique<DqnPolicy>(dqn, false, 1)
                                                     : makeNonLearningPolicy(name);
      std::vector<int> candidates_per_step;
      const EpisodeRecord got = agentDrivenEpisode(fixture.setup, std::move(policy), name, episode, candidates_per_step);
      EXPECT_EQ(got.steps, expected.record.steps) << name << " episode " << episode;
      EXPECT_EQ(got.actions, expected.record.actions) << name << " episode " << episode;
      EXPECT_EQ(got.removed, expected.record.removed) << name << " episode " << episode;
      EXPECT_EQ(got.discounted_return, expected.record.discounted_return) << name << " episode " << episode;
      EXPECT_EQ(candidates_per_step, expected.candidates_per_step) << name << " episode " << episode;
    }
  }
  std::filesystem::remove(checkpoint);
}

}  // namespace
}  // namespace deepbin::agent
