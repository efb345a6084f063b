// Tests of the step-wise session: an agent choosing the baseline's indices gets EpisodeRunner's
// episode bit for bit, oracle candidates are one removal per item in slot order, bad indices
// and steps outside an episode are refused without changing anything, and a constructed pile
// starts an episode on exactly the given poses.
#include "rollout/bin_picking_session.hpp"

#include "rollout/rollout_fixture.hpp"

#include "graspdb/grasp_database.hpp"
#include "policy/baseline_policies.hpp"
#include "policy/oracle_policies.hpp"
#include "rollout/episode_runner.hpp"

#include <gtest/gtest.h>

namespace deepbin {
namespace {

const testing::RolloutFixture& fixture() { return testing::rolloutFixture(); }

TEST(BinPickingSession, BaselineIndicesGiveTheRunnersEpisode) {
  BinPickingSession session(fixture().setup);
  EpisodeRunner runner(fixture().setup);
  for (std::int64_t episode = 0; episode < 3; ++episode) {
    session.reset(5, episode);
    std::mt19937_64 unused(0);
    std::vector<double> rewards;
    while (!session.done()) {
      std::vector<GraspAction> actions;
      for (const Candidate& c : session.candidates()) actions.push_back(c.action);
      rewards.push_back(
          session.step(chooseBaselineCandidate(BaselinePolicy::GreedyHighest, session.state(), actions, unused)).reward);
    }
    const RolloutEpisode expected = runner.run(parseRolloutPolicy("greedy_highest"), 5, episode);
    const EpisodeRecord got = session.record(0.0);
    EXPECT_EQ(got.steps, expected.record.steps);
    EXPECT_EQ(got.termination, expected.record.termination);
    EXPECT_EQ(got.discounted_return, expected.record.discounted_return);  // bit for bit
    EXPECT_EQ(discountedReturn(rewards, fixture().setup.sim.gamma), expected.record.discounted_return);
    EXPECT_EQ(session.candidatesPerStep(), expected.candidates_per_step);
    EXPECT_EQ(session.itemsAtStart(), expected.items_at_start);
  }
}

TEST(BinPickingSession, OracleCandidatesAreOneRemovalPerItemInSlotOrder) {
  BinPickingSession session(fixture().setup);
  const PileState& state = session.reset(2, 1, CandidateSource::Oracle);
  ASSERT_FALSE(state.items.empty());
  ASSERT_EQ(session.candidates().size(), state.items.size());
  for (std::size_t i = 0; i < state.items.size(); ++i) {
    EXPECT_EQ(session.candidates()[i].action.kind, GraspAction::Kind::OracleRemove);
    EXPECT_EQ(session.candidates()[i].action.item_id, state.items[i].item_id);
    EXPECT_EQ(session.candidates()[i].slot, static_cast<int>(i));
  }
  EXPECT_TRUE(session.candidatesPerStep().empty());  // the planner was not asked
  const int highest = chooseOracleSlot(OraclePolicy::Highest, state);
  const int removed_id = state.items[static_cast<std::size_t>(highest)].item_id;
  const StepResult& result = session.step(highest);
  ASSERT_EQ(result.removed_ids.size(), 1u);
  EXPECT_EQ(result.removed_ids[0], removed_id);
}

TEST(BinPickingSession, BadIndicesAndStepsOutsideAnEpisodeAreRefused) {
  BinPickingSession session(fixture().setup);
  EXPECT_THROW(session.step(0), InvalidAction);  // before any reset
  session.reset(3, 0);
  const int count = static_cast<int>(session.candidates().size());
  ASSERT_GT(count, 0);
  const PileState before = session.state();
  try {
    session.step(count);
    FAIL() << "index past the candidates accepted";
  } catch (const InvalidAction& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(count)), std::string::npos) << e.what();
  }
  EXPECT_THROW(session.step(-1), InvalidAction);  // there are candidates: no NoCandidate step
  EXPECT_EQ(session.state().step_index, before.step_index);
  EXPECT_FALSE(session.lastStep().has_value());
  while (!session.done()) session.step(session.candidates().empty() ? -1 : 0);
  EXPECT_THROW(session.step(0), InvalidAction);  // over
  EXPECT_TRUE(session.candidates().empty());
}

TEST(BinPickingSession, ConstructedPileStartsOnTheGivenPosesAndEmptyOneEndsWithNoCandidate) {
  BinPickingSession session(fixture().setup);
  ItemPose a;
  a.item_id = 0;
  a.position_m = {0.02, -0.01, 0.03};
  const PileState& state = session.placePile({a}, 7);
  ASSERT_EQ(state.items.size(), 1u);
  EXPECT_EQ(state.items[0].position_m, a.position_m);
  EXPECT_EQ(state.episode_id, 7);
  EXPECT_EQ(session.itemsAtStart(), 1);
  // No items: the episode is over at once, nothing to step.
  session.placePile({}, 8);
  EXPECT_TRUE(session.done());
  EXPECT_THROW(session.step(-1), InvalidAction);
  ItemPose unknown;
  unknown.item_id = 1000;
  EXPECT_THROW(session.placePile({unknown}, 9), std::invalid_argument);
  EXPECT_FALSE(session.running());
}

}  // namespace
}  // namespace deepbin
