// AgentCoordinator without processes: a hand-moved clock, messages as plain structs, the
// actions it sends captured. Session tracking (stale and duplicate messages, silent workers,
// restarts), workers kept apart, and the training checkpoint/curve commit order.
#include "agent/agent_coordinator.hpp"
#include "agent/training_files.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace deepbin::agent {
namespace {

using namespace std::chrono_literals;

PileState pileState(std::int64_t episode, int step, int items) {
  PileState state;
  state.episode_id = episode;
  state.step_index = step;
  for (int i = 0; i < items; ++i) {
    ItemPose pose;
    pose.item_id = i;
    pose.position_m = Eigen::Vector3d(0.01 * i, 0.0, 0.05 + 0.03 * i);
    state.items.push_back(pose);
  }
  return state;
}

StepResult stepResult(GraspAction::Kind kind, double reward, bool done) {
  StepResult result;
  result.action_kind = kind;
  result.reward = reward;
  result.grasp_succeeded = true;
  result.done = done;
  result.termination = done ? Termination::CrateEmpty : Termination::NotDone;
  return result;
}

struct SentAction {
  int worker_id;
  StepKey key;
  GraspAction::Kind kind;
};

/// A coordinator for the oracle policy `lowest` (no candidates needed) on a fake clock.
struct OracleHarness {
  explicit OracleHarness(AgentOptions options)
      : coordinator(options, "memq://", makeNonLearningPolicy("lowest"),
                    [this](int worker_id, const PendingAction& a) { sent.push_back({worker_id, a.key, a.action.kind}); },
                    nullptr, 0, [this] { return now; }) {
    coordinator.start();
  }
  void state(int worker, std::int64_t episode, int step, int items = 3) {
    coordinator.onPileState(worker, kCatalogHash, pileState(episode, step, items));
    EXPECT_EQ(coordinator.tick(), std::nullopt);
  }
  void result(int worker, std::int64_t episode, int step, double reward, bool done) {
    coordinator.onStepResult(worker, {episode, step}, stepResult(GraspAction::Kind::OracleRemove, reward, done));
    EXPECT_EQ(coordinator.tick(), std::nullopt);
  }
  /// Plays one whole episode of `steps` steps of `worker` (state, action, result each step).
  void playEpisode(int worker, std::int64_t episode, int steps, double reward) {
    for (int s = 0; s < steps; ++s) {
      state(worker, episode, s, steps - s);
      result(worker, episode, s, reward, s + 1 == steps);
    }
  }
  const WorkerSession& worker(int id) const { return coordinator.workers().at(id); }

  static constexpr std::uint64_t kCatalogHash = 0x1234;
  Clock::time_point now = Clock::time_point{} + 1000s;
  std::vector<SentAction> sent;
  AgentCoordinator coordinator;
};

AgentOptions multiWorkerOptions(int workers, int episodes) {
  AgentOptions options;
  options.workers = workers;
  options.episodes = episodes;
  options.worker_timeout_s = 5.0;
  options.gamma = 0.5;
  options.out_dir = (std::filesystem::temp_directory_path() / "deepbin_agent_core_test_unused").string();
  return options;
}

TEST(AgentCoordinator, DuplicateAndStaleMessagesAreNotActedOnTwice) {
  AgentOptions options = multiWorkerOptions(0, 5);  // one worker: --worker-id 0
  options.seed = 42;
  OracleHarness h(options);
  h.state(0, 7, 0);
  ASSERT_EQ(h.sent.size(), 1u);
  EXPECT_EQ(h.sent[0].key, (StepKey{7, 0}));
  EXPECT_EQ(h.sent[0].kind, GraspAction::Kind::OracleRemove);
  h.state(0, 7, 0);  // a duplicate of the state, right after our action: no second action
  EXPECT_EQ(h.sent.size(), 1u);
  h.result(0, 7, 0, 1.0, false);
  h.result(0, 7, 0, 1.0, false);  // a duplicate result: not counted again
  EXPECT_EQ(h.worker(0).steps, 1);
  h.state(0, 7, 1, 2);
  ASSERT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[1].key, (StepKey{7, 1}));
  h.coordinator.onStepResult(0, {7, 0}, stepResult(GraspAction::Kind::OracleRemove, 100.0, true));  // stale, reordered
  EXPECT_EQ(h.worker(0).steps, 1);
  EXPECT_TRUE(h.coordinator.records().empty()) << "a stale result must not end the episode";
  h.result(0, 7, 1, 1.0, true);
  ASSERT_EQ(h.coordinator.records().size(), 1u);
  EXPECT_EQ(h.coordinator.records()[0].steps, 2);
  // The keys of its pile (episodes.csv's seed, worker_id and episode_id columns).
  EXPECT_EQ(h.coordinator.records()[0].seed, std::optional<std::uint64_t>(options.seed));
  EXPECT_EQ(h.coordinator.records()[0].worker_id, std::optional<int>(0));
  EXPECT_EQ(h.coordinator.records()[0].episode_id, 7);
  EXPECT_DOUBLE_EQ(h.coordinator.records()[0].discounted_return, 1.0 + 0.5 * 1.0);
  h.state(0, 7, 1, 2);  // a late copy of an answered state
  EXPECT_EQ(h.sent.size(), 2u);
  // Another simulator's messages (worker 3) are not this agent's.
  h.state(3, 0, 0);
  EXPECT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.coordinator.workers().count(3), 0u);
}

TEST(AgentCoordinator, UnansweredActionIsResentAfterTheTimeout) {
  OracleHarness h(multiWorkerOptions(0, 5));
  h.state(0, 1, 0);
  ASSERT_EQ(h.sent.size(), 1u);
  h.now += 500ms;  // under --timeout-s (1 s)
  EXPECT_EQ(h.coordinator.tick(), std::nullopt);
  EXPECT_EQ(h.sent.size(), 1u);
  h.now += 600ms;
  EXPECT_EQ(h.coordinator.tick(), std::nullopt);
  ASSERT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[1].key, h.sent[0].key);
  EXPECT_EQ(h.worker(0).resends, 1);
}

TEST(AgentCoordinator, SilentWorkerIsLostAndItsUnfinishedEpisodeDiscarded) {
  OracleHarness h(multiWorkerOptions(2, 4));
  h.state(0, 0, 0);
  h.result(0, 0, 0, 1.0, false);  // worker 0: one step into a 3-step episode, then silence
  h.playEpisode(1, 0, 2, 2.0);
  ASSERT_EQ(h.coordinator.records().size(), 1u);
  // Worker 1 keeps talking; worker 0 does not, for longer than --worker-timeout-s.
  for (int i = 0; i < 3; ++i) {
    h.now += 2s;
    h.state(1, 1, 0);
  }
  EXPECT_FALSE(h.worker(0).healthy);
  EXPECT_EQ(h.worker(0).lost, 1);
  EXPECT_EQ(h.worker(0).discarded, 1);
  EXPECT_FALSE(h.worker(0).episode.has_value());
  EXPECT_TRUE(h.worker(1).healthy);
  EXPECT_EQ(h.worker(1).discarded, 0);
  // The rest go on: worker 1 finishes its episode and it is recorded; nothing of worker 0.
  h.result(1, 1, 0, 2.0, false);
  h.state(1, 1, 1, 1);
  h.result(1, 1, 1, 2.0, true);
  ASSERT_EQ(h.coordinator.records().size(), 2u);
  for (const int id : h.coordinator.recordWorkers()) EXPECT_EQ(id, 1);
  // Its remaining evaluation share went to the others: worker 1 may record past its own 2.
  h.playEpisode(1, 2, 1, 1.0);
  EXPECT_EQ(h.coordinator.records().size(), 3u);
  EXPECT_EQ(h.worker(1).recorded, 3);
}

TEST(AgentCoordinator, RestartedWorkerRejoinsAndIsRecordedAgain) {
  AgentOptions options = multiWorkerOptions(2, 100);
  OracleHarness h(options);
  h.playEpisode(0, 0, 2, 1.0);
  h.state(0, 1, 0);
  h.result(0, 1, 0, 1.0, false);  // mid-episode when the simulator dies
  h.now += 6s;
  EXPECT_EQ(h.coordinator.tick(), std::nullopt);
  ASSERT_FALSE(h.worker(0).healthy);
  // Restarted, counting its episodes from 0 again.
  const std::size_t sent_before = h.sent.size();
  h.state(0, 0, 0, 2);
  EXPECT_TRUE(h.worker(0).healthy);
  EXPECT_EQ(h.worker(0).restarts, 1);
  ASSERT_EQ(h.sent.size(), sent_before + 1) << "the restarted worker's new episode is acted on";
  EXPECT_EQ(h.sent.back().key, (StepKey{0, 0}));
  h.result(0, 0, 0, 3.0, false);
  h.state(0, 0, 1, 1);
  h.result(0, 0, 1, 3.0, true);
  ASSERT_EQ(h.coordinator.records().size(), 2u);
  EXPECT_EQ(h.coordinator.records()[1].episode_id, 0);
  EXPECT_DOUBLE_EQ(h.coordinator.records()[1].discounted_return, 3.0 + 0.5 * 3.0);
  EXPECT_EQ(h.worker(0).recorded, 2);
}

TEST(AgentCoordinator, InterleavedEpisodesOfTwoWorkersNeverMix) {
  OracleHarness h(multiWorkerOptions(2, 2));
  // Same episode ids on both workers; their steps and results arrive interleaved.
  h.state(0, 5, 0, 3);
  h.state(1, 5, 0, 2);
  ASSERT_EQ(h.sent.size(), 2u);
  h.result(1, 5, 0, 10.0, false);
  h.result(0, 5, 0, 1.0, false);
  h.state(0, 5, 1, 2);
  h.state(1, 5, 1, 1);
  h.result(0, 5, 1, 1.0, false);
  h.result(1, 5, 1, 10.0, true);  // worker 1: 2 steps
  h.state(0, 5, 2, 1);
  h.result(0, 5, 2, 1.0, true);   // worker 0: 3 steps
  ASSERT_EQ(h.coordinator.records().size(), 2u);
  std::map<int, EpisodeRecord> by_worker;
  for (std::size_t i = 0; i < h.coordinator.records().size(); ++i) {
    by_worker[h.coordinator.recordWorkers()[i]] = h.coordinator.records()[i];
  }
  ASSERT_EQ(by_worker.size(), 2u);
  EXPECT_EQ(by_worker[0].steps, 3);
  EXPECT_DOUBLE_EQ(by_worker[0].discounted_return, 1.0 + 0.5 + 0.25);
  EXPECT_EQ(by_worker[1].steps, 2);
  EXPECT_DOUBLE_EQ(by_worker[1].discounted_return, 10.0 + 5.0);
  for (const SentAction& a : h.sent) EXPECT_TRUE(a.worker_id == 0 || a.worker_id == 1);
  EXPECT_TRUE(h.coordinator.finished());
}

TEST(AgentCoordinator, CatalogMismatchStopsTheRun) {
  AgentOptions options = multiWorkerOptions(0, 5);
  std::vector<SentAction> sent;
  Clock::time_point now = Clock::time_point{} + 10s;
  AgentCoordinator c(options, "memq://", makeNonLearningPolicy("lowest"),
                     [&](int w, const PendingAction& a) { sent.push_back({w, a.key, a.action.kind}); }, nullptr,
                     /*expected_catalog_hash=*/0xabc, [&] { return now; });
  c.start();
  c.onPileState(0, 0xdef, pileState(0, 0, 2));
  EXPECT_EQ(c.tick(), std::optional<int>(7));
  EXPECT_TRUE(sent.empty());
}

TEST(AgentCoordinator, NoStateWithinTheFirstStateTimeoutFails) {
  OracleHarness h(multiWorkerOptions(0, 5));
  h.now += 29s;
  EXPECT_EQ(h.coordinator.tick(), std::nullopt);
  h.now += 2s;
  EXPECT_EQ(h.coordinator.tick(), std::optional<int>(3));
}

// ---- Training: checkpoint and curve, and what a resume takes back.

std::vector<std::string> dataLines(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::int64_t stepOfCurveLine(const std::string& line) {
  std::stringstream ls(line);
  std::string episode, step;
  std::getline(ls, episode, ',');
  std::getline(ls, step, ',');
  return std::stoll(step);
}

struct TrainingHarness {
  TrainingHarness(AgentOptions options, DqnAgent& dqn)
      : coordinator(options, "memq://", std::make_unique<DqnPolicy>(dqn, true, 3),
                    [this](int, const PendingAction& a) { sent.push_back(a); }, &dqn, 0, [this] { return now; }) {
    coordinator.start();
  }
  /// One episode of two steps: state + candidates, action, result (each step).
  void playEpisode(std::int64_t episode) {
    for (int s = 0; s < 2; ++s) {
      coordinator.onPileState(0, 99, pileState(episode, s, 3 - s));
      std::vector<PlannedCandidate> candidates;
      for (int item = 0; item < 3 - s; ++item) {
        GraspAction g;
        g.item_id = item;
        g.x_m = 0.01 * item;
        g.depth_m = 0.02;
        g.p_grasp = 0.5 + 0.1 * item;
        candidates.push_back({g, item});
      }
      coordinator.onCandidates(0, {episode, s}, candidates);
      ASSERT_EQ(coordinator.tick(), std::nullopt);
      ASSERT_FALSE(sent.empty());
      ASSERT_EQ(sent.back().key, (StepKey{episode, s}));
      coordinator.onStepResult(0, {episode, s}, stepResult(GraspAction::Kind::Grasp, 1.0, s == 1));
      ASSERT_EQ(coordinator.tick(), std::nullopt);
    }
  }
  Clock::time_point now = Clock::time_point{} + 100s;
  std::vector<PendingAction> sent;
  AgentCoordinator coordinator;
};

/// A training agent writing into `dir`, saving every `checkpoint_every` steps.
AgentOptions trainingOptions(const std::filesystem::path& dir, std::int64_t checkpoint_every) {
  AgentOptions options;
  options.policy = "dqn";
  options.train = true;
  options.train_steps = 1000;
  options.checkpoint_every = checkpoint_every;
  options.out_dir = dir.string();
  return options;
}

/// A tiny network with a small replay, for the training tests.
DqnConfig smallTrainingConfig() {
  DqnConfig config;
  config.replay_capacity = 64;
  config.hidden1 = 8;
  config.hidden2 = 4;
  return config;
}

// Learning from a rule's experience ([learner] behaviour = greedy_highest, bootstrap =
// behaviour, ε 0): the agent acts as the rule does (the highest item), and each transition
// keeps only the candidate the rule takes in the next state for its target.
TEST(AgentCoordinatorTraining, ARuleActsAndTheTargetsBootstrapOnItsNextChoice) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("deepbin_agent_core_rule_" + std::to_string(std::random_device{}()));
  std::filesystem::remove_all(dir);
  const AgentOptions options = trainingOptions(dir, 1000);
  DqnConfig config = smallTrainingConfig();
  config.epsilon_start = config.epsilon_end = 0.0;
  config.behaviour = BehaviourKind::GreedyHighest;
  config.bootstrap = BootstrapKind::Behaviour;
  DqnAgent dqn(config, FeatureKind::Simple, ModelKind::Mlp, 3, 11);
  TrainingHarness h(options, dqn);
  for (std::int64_t e = 0; e < 3; ++e) h.playEpisode(e);
  // pileState puts item i at z = 0.05 + 0.03 i: the rule takes the last item of each state.
  ASSERT_EQ(h.sent.size(), 6u);
  for (std::size_t i = 0; i < h.sent.size(); ++i) EXPECT_EQ(h.sent[i].action.item_id, i % 2 == 0 ? 2 : 1) << i;
  ASSERT_EQ(dqn.replay().size(), 6);
  for (int slot = 0; slot < 6; slot += 2) {
    ASSERT_EQ(dqn.replay().nextCandidateCount(slot), 1) << slot;  // of the next state's 2
    EXPECT_EQ(dqn.replay().get(slot).next_candidates.at(0).item_id, 1) << slot;
    EXPECT_EQ(dqn.replay().nextCandidateCount(slot + 1), 0) << slot + 1;  // terminal
  }
  std::filesystem::remove_all(dir);
}

TEST(AgentCoordinatorTraining, CheckpointIsTheCommitPointOfCurveAndResume) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("deepbin_agent_core_training_" + std::to_string(std::random_device{}()));
  std::filesystem::remove_all(dir);
  AgentOptions options = trainingOptions(dir, 3);
  const DqnConfig config = smallTrainingConfig();
  const int catalog_size = 3;
  {
    DqnAgent dqn(config, FeatureKind::Simple, ModelKind::Mlp, catalog_size, 11);
    TrainingHarness h(options, dqn);
    for (std::int64_t e = 0; e < 4; ++e) h.playEpisode(e);
    // Two observed transitions per episode; checkpoints at 3 and 6 steps (8 observed).
    EXPECT_EQ(dqn.steps(), 8);
    // The first step of each episode bootstraps over the second step's candidates; the
    // second step is terminal.
    ASSERT_EQ(dqn.replay().size(), 8);
    for (int slot = 0; slot < 8; ++slot) {
      if (slot % 2 == 0) {
        EXPECT_FALSE(dqn.replay().done(slot)) << slot;
        EXPECT_EQ(dqn.replay().nextCandidateCount(slot), 2) << slot;
      } else {
        EXPECT_TRUE(dqn.replay().done(slot)) << slot;
        EXPECT_EQ(dqn.replay().nextCandidateCount(slot), 0) << slot;
      }
    }
    ASSERT_EQ(h.coordinator.curve().rows().size(), 4u);
    // On disk: the checkpoint of step 6, and the curve as it was when that was written (the
    // episode that ended on step 6 is recorded after its transition, so after the save).
    const DqnAgent saved = DqnAgent::loadCheckpoint((dir / "checkpoint.bin").string(), catalog_size);
    EXPECT_EQ(saved.steps(), 6);
    const std::vector<std::string> curve_rows = dataLines(dir / "curve.csv");
    ASSERT_EQ(curve_rows.size(), 2u);
    for (const std::string& row : curve_rows) EXPECT_LE(stepOfCurveLine(row), saved.steps()) << row;
    EXPECT_EQ(dataLines(dir / "curve_workers.csv").size(), curve_rows.size());
    EXPECT_TRUE(std::filesystem::exists(dir / "replay.bin"));
  }
  // A later save's curve rows whose checkpoint never landed (killed in between) are not
  // taken back by a resume: it trusts the checkpoint.
  {
    std::ofstream curve(dir / "curve.csv", std::ios::app);
    curve << "3,9,1.5,1.5,0.9,0\n";
    std::ofstream workers(dir / "curve_workers.csv", std::ios::app);
    workers << "2,0,3,2,1.5\n";
  }
  options.resume = true;
  DqnAgent resumed = DqnAgent::loadCheckpoint((dir / "checkpoint.bin").string(), catalog_size);
  TrainingHarness h(options, resumed);
  ASSERT_EQ(h.coordinator.curve().rows().size(), 2u);
  EXPECT_EQ(h.coordinator.curve().rows()[0].step, 2);
  EXPECT_EQ(h.coordinator.curve().rows()[1].step, 4);
  h.playEpisode(10);
  h.coordinator.finish();
  // The final save: the curve continues after the kept rows, each row with its worker.
  const std::vector<std::string> curve_rows = dataLines(dir / "curve.csv");
  ASSERT_EQ(curve_rows.size(), 3u);
  EXPECT_EQ(stepOfCurveLine(curve_rows[2]), 8);
  const std::vector<std::string> worker_rows = dataLines(dir / "curve_workers.csv");
  ASSERT_EQ(worker_rows.size(), 3u);
  EXPECT_EQ(worker_rows[2].rfind("2,0,10,2,", 0), 0u) << worker_rows[2];
  ASSERT_TRUE(std::filesystem::exists(dir / "train_summary.json"));
  // The summary names what was trained, as the agent ran it (not only as the config file said).
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "train_summary.json"));
  EXPECT_EQ(summary.at("learner").at("features"), toString(resumed.featureKind()));
  EXPECT_EQ(summary.at("learner").at("ensemble_size"), resumed.ensembleSize());
  EXPECT_EQ(summary.at("learner").at("lr_decay_steps"), resumed.config().lr_decay_steps);
  EXPECT_EQ(DqnAgent::loadCheckpoint((dir / "checkpoint.bin").string(), catalog_size).steps(), 8);
  std::filesystem::remove_all(dir);
}

TEST(TrainingFiles, MalformedWorkerRowIsRejectedNamingTheFile) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("deepbin_agent_core_rows_" + std::to_string(std::random_device{}()) + ".csv");
  {
    std::ofstream out(path);
    out << "row,worker_id,episode_id,steps,return\n0,1,2,3,4.5\n5,1,2,3\n";
  }
  EXPECT_EQ(reloadWorkerRows(path, 1).size(), 1u);
  try {
    reloadWorkerRows(path, 2);
    ADD_FAILURE() << "a short row was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(reloadWorkerRows(path.string() + ".missing", 3).empty());
  std::filesystem::remove(path);
}

TEST(TrainingFiles, WorkerEpisodesCsvNumbersRowsAfterTheEarlierOnes) {
  EpisodeRecord r;
  r.episode_id = 42;
  r.steps = 3;
  r.discounted_return = 0.25;
  const std::string csv = workerEpisodesCsv({"0,1,7,2,1", "1,0,8,2,1"}, {r}, {5});
  EXPECT_EQ(csv, "row,worker_id,episode_id,steps,return\n0,1,7,2,1\n1,0,8,2,1\n2,5,42,3,0.25\n");
}


TEST(AgentCoordinator, LongEvaluationHoldsBoundedRecordsAndItsSummaryMatchesTheStreamedFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("deepbin_agent_core_long_" + std::to_string(std::random_device{}()));
  std::filesystem::remove_all(dir);
  const int episodes = 10000;
  AgentOptions options = multiWorkerOptions(0, episodes);
  options.out_dir = dir.string();
  const auto level = spdlog::get_level();
  spdlog::set_level(spdlog::level::warn);  // (one info line per episode otherwise)
  {
    OracleHarness h(options);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> reward(-1.0, 2.0);
    for (int e = 0; e < episodes; ++e) {
      h.playEpisode(0, e, 1 + e % 3, reward(rng));
      ASSERT_LE(h.coordinator.records().size(), AgentCoordinator::kKeptRecords);
      h.sent.clear();
    }
    EXPECT_TRUE(h.coordinator.finished());
    EXPECT_EQ(h.coordinator.recordedEpisodes(), static_cast<std::size_t>(episodes));
    EXPECT_EQ(h.coordinator.records().size(), AgentCoordinator::kKeptRecords);
    EXPECT_EQ(h.coordinator.recordWorkers().size(), AgentCoordinator::kKeptRecords);
    EXPECT_EQ(h.coordinator.records().back().episode_id, episodes - 1);
    h.coordinator.finish();
  }
  spdlog::set_level(level);
  // Every episode is in the streamed file; the summary is that of its rows.
  const std::vector<std::string> rows = dataLines(dir / "episodes.csv");
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(episodes));
  std::vector<EpisodeRecord> from_file;
  for (const std::string& row : rows) {
    const EpisodeRecord r = parseEpisodesCsvRow(row);
    // Episode e has 1 + e % 3 steps and starts with as many items; the harness's oracle
    // removals remove nothing, so each step costs a failed grasp's robot time.
    ASSERT_EQ(r.items_at_start, 1 + r.episode_id % 3) << row;
    ASSERT_EQ(r.actions, r.steps) << row;
    ASSERT_NEAR(r.robot_time_s, r.steps * RobotTimeModel{}.failedGrasp_s(), 1e-9) << row;
    from_file.push_back(r);
  }
  EXPECT_EQ(from_file.front().episode_id, 0);
  EXPECT_EQ(from_file.back().episode_id, episodes - 1);
  const EvaluationSummary expected = summarize(from_file, 1.0);
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  EXPECT_EQ(summary.at("episodes").get<int>(), episodes);
  EXPECT_EQ(summary.at("mean_return").get<double>(), expected.mean_return);
  EXPECT_NEAR(summary.at("sd_return").get<double>(), expected.sd_return, 1e-12);
  EXPECT_NEAR(summary.at("ci95").get<double>(), expected.ci95, 1e-12);
  EXPECT_EQ(summary.at("steps").get<int>(), expected.steps);
  EXPECT_EQ(summary.at("actions").get<int>(), expected.actions);
  EXPECT_EQ(summary.at("mean_clearance").get<double>(), expected.mean_clearance);
  EXPECT_NEAR(summary.at("robot_time_s").get<double>(), expected.robot_time_s, 1e-6);
  EXPECT_GT(expected.robot_time_s, 0.0);
  EXPECT_EQ(summary.at("picks_per_hour").get<double>(), 0.0);  // nothing removed
  EXPECT_EQ(summary.at("terminations").at("crate_empty").get<int>(), episodes);
  EXPECT_EQ(dataLines(dir / "episode_workers.csv").size(), static_cast<std::size_t>(episodes));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().string().find(".partial"), std::string::npos) << "left behind: " << entry.path();
  }
  std::filesystem::remove_all(dir);
}


TEST(AgentCoordinator, JunkWorkerIdsDoNotGrowTheSessionsWithoutBound) {
  OracleHarness h(multiWorkerOptions(2, 10));
  h.state(0, 0, 0);
  for (int id = 1; id < 5000; ++id) h.coordinator.onPileState(id, OracleHarness::kCatalogHash, pileState(0, 0, 3));
  EXPECT_LE(h.coordinator.workers().size(), 64u);
  EXPECT_EQ(h.coordinator.workers().count(0), 1u) << "a known worker keeps its session";
  EXPECT_EQ(h.coordinator.workers().count(1), 1u) << "an expected worker among the first ids is served";
}

// Issue #27: candidates for far-future steps of the live worker (junk or hostile, valid
// otherwise) once pushed the live step's candidates out of the session's 8 kept sets, and
// the agent waited for candidates that had arrived. The live set stays; the flood is dropped.
TEST(AgentCoordinator, CandidatesForFarFutureStepsDoNotPushOutTheLiveOnes) {
  AgentOptions options = multiWorkerOptions(0, 5);
  std::vector<PendingAction> sent;
  Clock::time_point now = Clock::time_point{} + 1000s;
  AgentCoordinator coordinator(options, "memq://", makeNonLearningPolicy("greedy"),
                               [&sent](int, const PendingAction& a) { sent.push_back(a); }, nullptr, 0, [&now] { return now; });
  coordinator.start();
  auto candidateOn = [](int item_id, double p) {
    GraspAction g;
    g.item_id = item_id;
    g.p_grasp = p;
    return std::vector<PlannedCandidate>{{g, 0}};
  };
  coordinator.onPileState(0, 0x1234, pileState(3, 0, 3));
  coordinator.onCandidates(0, {3, 0}, candidateOn(2, 0.8));  // the live step's, then a flood
  for (int k = 0; k < 100; ++k) coordinator.onCandidates(0, {3 + 1000 + k, 0}, candidateOn(1, 0.9));
  for (int k = 0; k < 100; ++k) coordinator.onCandidates(0, {3, 5 + k}, candidateOn(0, 0.9));
  EXPECT_LE(coordinator.workers().at(0).candidates.size(), AgentCoordinator::kCandidateSetsKept);
  EXPECT_EQ(coordinator.tick(), std::nullopt);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].key, (StepKey{3, 0}));
  EXPECT_EQ(sent[0].action.item_id, 2) << "the live step's candidate, not a flooded one";
  // A flood before the live candidates arrive leaves room for them too.
  coordinator.onStepResult(0, {3, 0}, stepResult(GraspAction::Kind::Grasp, 1.0, false));
  coordinator.onPileState(0, 0x1234, pileState(3, 1, 2));
  for (int k = 0; k < 100; ++k) coordinator.onCandidates(0, {3, 50 + k}, candidateOn(0, 0.9));
  coordinator.onCandidates(0, {3, 1}, candidateOn(1, 0.7));
  EXPECT_EQ(coordinator.tick(), std::nullopt);
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(sent[1].key, (StepKey{3, 1}));
  EXPECT_EQ(sent[1].action.item_id, 1);
}

// Issue #27: a junk copy of a state (a flipped bit in its episode or step id, valid otherwise)
// that skips ahead of the protocol once made the agent act on a step the simulator never
// reached; the live states after it looked older, and the worker stalled. Such a state is now
// taken only when it comes again, as a simulator's re-published state does.
TEST(AgentCoordinator, AStateSkippingAheadIsTakenOnlyWhenItComesAgain) {
  OracleHarness h(multiWorkerOptions(0, 5));
  h.state(0, 3, 0);
  ASSERT_EQ(h.sent.size(), 1u);
  h.result(0, 3, 0, 1.0, false);
  h.state(0, 3, 7);  // once: junk
  h.state(0, 11, 0);
  EXPECT_EQ(h.sent.size(), 1u) << "acted on a state that skipped ahead, seen once";
  h.state(0, 3, 1, 2);  // the live next step
  ASSERT_EQ(h.sent.size(), 2u);
  EXPECT_EQ(h.sent[1].key, (StepKey{3, 1}));
  h.result(0, 3, 1, 1.0, true);
  EXPECT_EQ(h.coordinator.records().size(), 1u);
  // A simulator that moved on for real (a later --first-episode) re-publishes its state.
  h.state(0, 20, 0);
  EXPECT_EQ(h.sent.size(), 2u);
  h.state(0, 20, 0);
  ASSERT_EQ(h.sent.size(), 3u);
  EXPECT_EQ(h.sent[2].key, (StepKey{20, 0}));
  // The next episode's start after one ends is the protocol's next state: no wait.
  h.result(0, 20, 0, 1.0, true);
  h.state(0, 21, 0);
  ASSERT_EQ(h.sent.size(), 4u);
  EXPECT_EQ(h.sent[3].key, (StepKey{21, 0}));
}

}  // namespace
}  // namespace deepbin::agent
