// Tests of in-process rollouts: episodes are a function of (seed, episode id, policy) only,
// the same in one process or spread over forked workers, a DQN checkpoint chooses by its q,
// and bad policy names and checkpoints are refused.
#include "rollout/episode_runner.hpp"

#include "rollout/rollout_fixture.hpp"

#include "graspdb/grasp_database.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

namespace deepbin {
namespace {

const testing::RolloutFixture& fixture() { return testing::rolloutFixture(); }

void expectSameEpisode(const RolloutEpisode& a, const RolloutEpisode& b) {
  EXPECT_EQ(a.record.episode_id, b.record.episode_id);
  EXPECT_EQ(a.record.steps, b.record.steps);
  EXPECT_EQ(a.record.removed, b.record.removed);
  EXPECT_EQ(a.record.fell_out, b.record.fell_out);
  EXPECT_EQ(a.record.termination, b.record.termination);
  EXPECT_EQ(a.record.discounted_return, b.record.discounted_return);  // bit for bit
  EXPECT_EQ(a.candidates_per_step, b.candidates_per_step);
  EXPECT_EQ(a.items_at_start, b.items_at_start);
  EXPECT_EQ(a.record.items_at_start, b.record.items_at_start);
  EXPECT_EQ(a.record.grasp_attempts, b.record.grasp_attempts);
  EXPECT_EQ(a.record.grasp_successes, b.record.grasp_successes);
  EXPECT_EQ(a.record.pushes, b.record.pushes);
  EXPECT_EQ(a.record.actions, b.record.actions);
  EXPECT_EQ(a.record.clearance, b.record.clearance);
  EXPECT_EQ(a.record.robot_time_s, b.record.robot_time_s);
}

TEST(EpisodeRunner, SameSeedSameEpisodeDifferentSeedOtherPile) {
  EpisodeRunner runner(fixture().setup);
  const RolloutPolicy random = parseRolloutPolicy("random");
  const RolloutEpisode a = runner.run(random, 7, 3);
  const RolloutEpisode other = runner.run(random, 7, 4);  // in between: the runner keeps no state
  const RolloutEpisode b = runner.run(random, 7, 3);
  expectSameEpisode(a, b);
  EXPECT_EQ(a.items_at_start, 5);
  EXPECT_GT(a.record.steps, 0);
  EXPECT_EQ(static_cast<int>(a.candidates_per_step.size()), a.record.steps);  // one plan per choice
  EXPECT_NE(a.record.termination, Termination::NotDone);
  (void)other;
}

TEST(EpisodeRunner, OracleHighestRemovesEveryItemWithoutPlanning) {
  EpisodeRunner runner(fixture().setup);
  const RolloutEpisode e = runner.run(parseRolloutPolicy("highest"), 1, 1);
  EXPECT_TRUE(e.candidates_per_step.empty());
  EXPECT_EQ(e.record.removed + e.record.fell_out, e.items_at_start);
  EXPECT_EQ(e.record.termination, Termination::CrateEmpty);
  // The record knows the pile it started from; every oracle removal is a successful grasp.
  EXPECT_EQ(e.record.items_at_start, e.items_at_start);
  EXPECT_DOUBLE_EQ(e.record.clearance, static_cast<double>(e.record.removed) / e.items_at_start);
  EXPECT_EQ(e.record.grasp_successes, e.record.removed);
  EXPECT_EQ(e.record.actions, e.record.steps);
  EXPECT_NEAR(e.record.robot_time_s, e.record.removed * RobotTimeModel{}.successfulGrasp_s(), 1e-9);
}

TEST(RunEpisodes, ForkedWorkersGiveTheSameEpisodesInOrder) {
  const RolloutPolicy greedy = parseRolloutPolicy("greedy_highest");
  const std::vector<RolloutEpisode> one = runEpisodes(fixture().setup, greedy, 11, 5, 6, 1);
  const std::vector<RolloutEpisode> three = runEpisodes(fixture().setup, greedy, 11, 5, 6, 3);
  ASSERT_EQ(one.size(), 6u);
  ASSERT_EQ(three.size(), 6u);
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].record.episode_id, static_cast<std::int64_t>(5 + i));
    expectSameEpisode(one[i], three[i]);
  }
  EXPECT_TRUE(runEpisodes(fixture().setup, greedy, 11, 0, 0, 2).empty());
}

std::string tempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("deepbin_rollout_test_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

// A linear phi_simple checkpoint whose q is the target item's z (every other weight 0): its
// greedy choice is greedy_highest's (ties in z, where greedy_highest looks at p_g, do not
// occur in a settled pile), so every episode must be greedy_highest's, bit for bit.
std::string targetHeightCheckpoint(const std::string& name, int catalog_size) {
  DqnAgent agent(DqnConfig{}, FeatureKind::Simple, ModelKind::Linear, catalog_size, 1);
  agent.online().parameters().setZero();
  agent.online().layer1Weights()(0, agent.online().shape().state_dim + 2) = 1.0f;  // action block: [depth, p_g, z]
  agent.syncTarget();
  const std::string path = tempPath(name);
  agent.saveCheckpoint(path);
  return path;
}

TEST(EpisodeRunner, DqnCheckpointChoosesByItsQ) {
  const int catalog_size = static_cast<int>(fixture().catalog.items.size());
  const std::string path = targetHeightCheckpoint("height.ckpt", catalog_size);
  const RolloutPolicy dqn = parseRolloutPolicy("dqn", path);
  EXPECT_TRUE(dqn.isDqn());
  const RolloutPolicy highest = parseRolloutPolicy("greedy_highest");
  // Grasps only: greedy_highest grasps before it pushes, the height network would push a
  // higher item instead.
  RolloutSetup grasps_only = fixture().setup;
  grasps_only.planner.pushes = false;
  EpisodeRunner runner(grasps_only);
  int steps = 0;
  for (std::int64_t e = 0; e < 4; ++e) {
    const RolloutEpisode a = runner.run(dqn, 3, e), b = runner.run(highest, 3, e);
    expectSameEpisode(a, b);
    steps += a.record.steps;
  }
  EXPECT_GT(steps, 4);
  // Forked workers load the checkpoint themselves and give the same episodes.
  const std::vector<RolloutEpisode> forked = runEpisodes(grasps_only, dqn, 3, 0, 4, 2);
  for (std::int64_t e = 0; e < 4; ++e) expectSameEpisode(forked[static_cast<std::size_t>(e)], runner.run(highest, 3, e));
  std::filesystem::remove(path);
}

TEST(EpisodeRunner, BadCheckpointsAreRefusedNamingTheFile) {
  EpisodeRunner runner(fixture().setup);
  const std::string missing = tempPath("missing.ckpt");
  try {
    runner.run(parseRolloutPolicy("dqn", missing), 1, 0);
    FAIL() << "missing checkpoint accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  const int catalog_size = static_cast<int>(fixture().catalog.items.size());
  const std::string other = targetHeightCheckpoint("other.ckpt", catalog_size + 1);
  try {
    runner.run(parseRolloutPolicy("dqn", other), 1, 0);
    FAIL() << "checkpoint for another catalog accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("catalog"), std::string::npos) << e.what();
  }
  // In forked workers the failure comes back as an error, not as missing episodes.
  EXPECT_THROW(runEpisodes(fixture().setup, parseRolloutPolicy("dqn", other), 1, 0, 2, 2), std::runtime_error);
  std::filesystem::remove(other);
}

TEST(RolloutPolicy, UnknownNamesAndMissingSetupAreRefused) {
  try {
    parseRolloutPolicy("dqn");
    FAIL() << "dqn accepted without a checkpoint";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'dqn'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parseRolloutPolicy("greedy", "some.ckpt"), std::invalid_argument);
  EXPECT_THROW(parseRolloutPolicy("dqn_typo"), std::invalid_argument);
  EXPECT_TRUE(parseRolloutPolicy("lowest").isOracle());
  EXPECT_FALSE(parseRolloutPolicy("greedy").isOracle());
  RolloutSetup empty;
  EXPECT_THROW(EpisodeRunner{empty}, std::invalid_argument);
  EXPECT_THROW(runEpisodes(fixture().setup, parseRolloutPolicy("random"), 1, 0, -1, 1), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
