// SimServer without processes: a small box catalog, a hand-moved clock, actions as encoded
// bytes, every published message recorded. Only this worker's current step is executed, once;
// stale, foreign and malformed actions change nothing; silence re-publishes the state; an
// episode's end starts the next one (or, after max_episodes, ends the serving after a grace).
#include "sim_service/sim_server.hpp"

#include "catalog/primitive_parts.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <variant>
#include <vector>

namespace deepbin::sim_service {
namespace {

using namespace std::chrono_literals;
namespace tx = deepbin::transport;

Catalog boxCatalog() {
  Catalog catalog;
  for (int i = 0; i < 4; ++i) {
    catalog.items.push_back(assembleItem("box_" + std::to_string(i), "box",
                                         {makeBoxPart({0.03 + 0.005 * i, 0.03, 0.02 + 0.004 * i})}, 600.0,
                                         {0.8f, 0.3f, 0.2f}));
  }
  return catalog;
}

using Published = std::variant<deepbin::sim_info_t, deepbin::pile_state_t, deepbin::step_result_t>;

/// Records what the server publishes, in order.
struct RecordingOutbox : SimOutbox {
  void publish(const deepbin::sim_info_t& info) override { sent.emplace_back(info); }
  void publish(const deepbin::pile_state_t& state) override { sent.emplace_back(state); }
  void publish(const deepbin::step_result_t& result) override { sent.emplace_back(result); }
  template <class Message>
  std::vector<Message> all() const {
    std::vector<Message> out;
    for (const Published& p : sent) {
      if (const auto* m = std::get_if<Message>(&p)) out.push_back(*m);
    }
    return out;
  }
  std::vector<Published> sent;
};

SimServerOptions serverOptions() {
  SimServerOptions options;
  options.worker_id = 3;
  options.seed = 17;
  options.first_episode = 4;
  options.action_timeout_s = 0.5;
  return options;
}

/// A served PileSim of `items` boxes per episode on a hand-moved clock, started.
struct Harness {
  explicit Harness(int items, SimServerOptions options = serverOptions())
      : catalog(boxCatalog()), sim(catalog, configWith(items)),
        server(sim, options, kCatalogHash, outbox, [this] { return now; }) {
    server.start();
  }
  static SimConfig configWith(int items) {
    SimConfig config;
    config.items_per_episode = items;
    return config;
  }
  /// The encoded oracle removal of the current state's first item, addressed to (worker, episode, step).
  std::vector<std::uint8_t> removal(int worker, std::int64_t episode, int step) const {
    GraspAction action;
    action.kind = GraspAction::Kind::OracleRemove;
    action.item_id = sim.state().items.at(0).item_id;
    return tx::encodeMessage(tx::toMessage(action, {0, worker, episode, step}));
  }
  std::vector<std::uint8_t> currentRemoval() const {
    return removal(3, sim.state().episode_id, sim.state().step_index);
  }
  ActionVerdict send(const std::vector<std::uint8_t>& bytes) { return server.onAction(bytes.data(), bytes.size()); }

  static constexpr std::uint64_t kCatalogHash = 0xabcdef;
  Catalog catalog;
  PileSim sim;
  RecordingOutbox outbox;
  Clock::time_point now = Clock::time_point{} + 1000s;
  SimServer server;
};

/// A message encoded without validation (for spoiled ones).
std::vector<std::uint8_t> rawEncode(const deepbin::grasp_action_t& msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  EXPECT_GT(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), 0);
  return bytes;
}

TEST(SimServer, StartPublishesTheEpisodesSimInfoThenItsFirstState) {
  Harness h(2);
  ASSERT_EQ(h.outbox.sent.size(), 2u);
  const auto& info = std::get<deepbin::sim_info_t>(h.outbox.sent[0]);
  const auto& state = std::get<deepbin::pile_state_t>(h.outbox.sent[1]);
  EXPECT_EQ(info.worker_id, 3);
  EXPECT_EQ(info.episode_id, 4);
  EXPECT_EQ(info.base_seed, 17);
  EXPECT_EQ(static_cast<std::uint64_t>(info.pile_seed), h.server.pileSeed());
  EXPECT_EQ(info.items_per_episode, 2);
  EXPECT_EQ(state.episode_id, 4);
  EXPECT_EQ(state.step_index, 0);
  EXPECT_EQ(state.num_items, static_cast<int>(h.sim.state().items.size()));
  EXPECT_EQ(static_cast<std::uint64_t>(state.catalog_hash), Harness::kCatalogHash);
}

TEST(SimServer, RepeatedActionIsSteppedOnceAndAnsweredWithTheSameResult) {
  Harness h(3);
  const std::vector<std::uint8_t> action = h.currentRemoval();
  h.outbox.sent.clear();
  EXPECT_EQ(h.send(action).outcome, ActionOutcome::Executed);
  ASSERT_EQ(h.outbox.sent.size(), 2u);  // the result, then the next state
  const auto first_result = std::get<deepbin::step_result_t>(h.outbox.sent[0]);
  EXPECT_EQ(first_result.step_index, 0);
  EXPECT_EQ(std::get<deepbin::pile_state_t>(h.outbox.sent[1]).step_index, 1);
  const std::size_t items_after = h.sim.state().items.size();

  const ActionVerdict again = h.send(action);
  EXPECT_EQ(again.outcome, ActionOutcome::ResultResent);
  EXPECT_EQ(h.server.counts().steps_executed, 1);
  EXPECT_EQ(h.server.counts().duplicates_answered, 1);
  EXPECT_EQ(h.sim.state().step_index, 1);
  EXPECT_EQ(h.sim.state().items.size(), items_after);
  ASSERT_EQ(h.outbox.sent.size(), 4u);  // the same result again, and the current state
  EXPECT_EQ(tx::encodeMessage(std::get<deepbin::step_result_t>(h.outbox.sent[2])), tx::encodeMessage(first_result));
  EXPECT_EQ(std::get<deepbin::pile_state_t>(h.outbox.sent[3]).step_index, 1);
}

TEST(SimServer, StaleActionsOfAnOldStepOrEpisodeOrAFutureStepAreIgnored) {
  Harness h(4);
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);  // now at step 2
  h.outbox.sent.clear();
  for (const auto& [episode, step] : {StepKey{4, 0}, StepKey{3, 2}, StepKey{4, 5}, StepKey{5, 0}}) {
    const ActionVerdict verdict = h.send(h.removal(3, episode, step));
    EXPECT_EQ(verdict.outcome, ActionOutcome::Stale) << episode << ":" << step;
    EXPECT_NE(verdict.reason.find("current episode 4 step 2"), std::string::npos) << verdict.reason;
  }
  EXPECT_TRUE(h.outbox.sent.empty());
  EXPECT_EQ(h.server.counts().steps_executed, 2);
  EXPECT_EQ(h.sim.state().step_index, 2);
  EXPECT_EQ(h.server.rejections().count("stale action ignored"), 4u);
}

TEST(SimServer, ActionForAnotherWorkerIsIgnored) {
  Harness h(2);
  h.outbox.sent.clear();
  const ActionVerdict verdict = h.send(h.removal(4, 4, 0));  // the current episode and step, but worker 4
  EXPECT_EQ(verdict.outcome, ActionOutcome::ForeignWorker);
  EXPECT_TRUE(h.outbox.sent.empty());
  EXPECT_EQ(h.server.counts().steps_executed, 0);
  EXPECT_EQ(h.server.rejections().count("action for another worker ignored"), 1u);
}

TEST(SimServer, MalformedActionsAreRejectedWithAReasonAndNotStepped) {
  Harness h(2);
  const std::vector<std::uint8_t> good_bytes = h.currentRemoval();
  deepbin::grasp_action_t good;
  ASSERT_EQ(good.decode(good_bytes.data(), 0, static_cast<int>(good_bytes.size())), static_cast<int>(good_bytes.size()));
  deepbin::grasp_action_t nan_pose = good;
  nan_pose.grasp.x_m = std::numeric_limits<double>::quiet_NaN();
  deepbin::grasp_action_t unknown_kind = good;
  unknown_kind.kind = 9;
  std::vector<std::uint8_t> wrong_version = rawEncode(good);
  wrong_version[0] ^= 0x5a;  // the type fingerprint: another (version of the) type
  std::vector<std::uint8_t> truncated = rawEncode(good);
  truncated.resize(truncated.size() / 2);
  deepbin::grasp_action_t unknown_item = good;
  unknown_item.grasp.item_id = 4;  // the catalog has ids 0 .. 3

  struct Case {
    const char* what;
    std::vector<std::uint8_t> bytes;
    const char* reason_names;
  };
  const std::vector<Case> cases = {
      {"NaN pose", rawEncode(nan_pose), "x_m = nan is not finite"},
      {"unknown kind", rawEncode(unknown_kind), "kind = 9 is not a known action kind"},
      {"wrong version", wrong_version, "fingerprint"},
      {"truncated", truncated, "grasp_action_t"},
      {"unknown item", rawEncode(unknown_item), "item_id"},
  };
  h.outbox.sent.clear();
  for (const Case& c : cases) {
    const ActionVerdict verdict = h.send(c.bytes);
    EXPECT_EQ(verdict.outcome, ActionOutcome::Malformed) << c.what;
    EXPECT_NE(verdict.reason.find(c.reason_names), std::string::npos) << c.what << ": " << verdict.reason;
  }
  EXPECT_TRUE(h.outbox.sent.empty());
  EXPECT_EQ(h.server.counts().steps_executed, 0);
  EXPECT_EQ(h.sim.state().step_index, 0);
  EXPECT_EQ(h.server.rejections().count("malformed action rejected"), cases.size());
  // The good action still works afterwards.
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);
}

TEST(SimServer, ActionTheSimulatorRefusesIsRejectedAndTheStateKept) {
  Harness h(2);
  GraspAction action;
  action.kind = GraspAction::Kind::OracleRemove;
  action.item_id = -1;
  // An id of the catalog that is not in the pile (two of four boxes are).
  for (int id = 0; id < 4; ++id) {
    bool in_pile = false;
    for (const ItemPose& item : h.sim.state().items) in_pile = in_pile || item.item_id == id;
    if (!in_pile) action.item_id = id;
  }
  ASSERT_GE(action.item_id, 0);
  h.outbox.sent.clear();
  const ActionVerdict verdict = h.send(tx::encodeMessage(tx::toMessage(action, {0, 3, 4, 0})));
  EXPECT_EQ(verdict.outcome, ActionOutcome::Invalid);
  EXPECT_NE(verdict.reason.find("episode 4 step 0"), std::string::npos) << verdict.reason;
  EXPECT_TRUE(h.outbox.sent.empty());
  EXPECT_EQ(h.sim.state().step_index, 0);
  EXPECT_EQ(h.server.rejections().count("invalid action rejected"), 1u);
}

TEST(SimServer, SilenceForTheActionTimeoutRepublishesTheState) {
  Harness h(3);
  h.outbox.sent.clear();
  h.now += 400ms;
  EXPECT_TRUE(h.server.tick());
  EXPECT_TRUE(h.outbox.sent.empty());
  h.now += 100ms;  // 0.5 s of silence
  EXPECT_TRUE(h.server.tick());
  ASSERT_EQ(h.outbox.sent.size(), 1u);
  const auto& state = std::get<deepbin::pile_state_t>(h.outbox.sent[0]);
  EXPECT_EQ(state.episode_id, 4);
  EXPECT_EQ(state.step_index, 0);
  EXPECT_EQ(h.server.counts().state_republished, 1);
  // A step publishes the next state, and the timer counts from there.
  h.now += 300ms;
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);
  h.outbox.sent.clear();
  h.now += 400ms;
  h.server.tick();
  EXPECT_TRUE(h.outbox.sent.empty());
  h.now += 100ms;
  h.server.tick();
  ASSERT_EQ(h.outbox.all<deepbin::pile_state_t>().size(), 1u);
  EXPECT_EQ(h.outbox.all<deepbin::pile_state_t>()[0].step_index, 1);
}

TEST(SimServer, EpisodeEndResetsThePileUnderTheNextEpisodeId) {
  Harness h(2);
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);
  h.outbox.sent.clear();
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);  // the crate is empty now
  ASSERT_EQ(h.outbox.sent.size(), 3u);  // the last result, the new episode's info and first state
  const auto& result = std::get<deepbin::step_result_t>(h.outbox.sent[0]);
  EXPECT_TRUE(result.episode_done);
  EXPECT_EQ(result.episode_id, 4);
  EXPECT_EQ(std::get<deepbin::sim_info_t>(h.outbox.sent[1]).episode_id, 5);
  const auto& state = std::get<deepbin::pile_state_t>(h.outbox.sent[2]);
  EXPECT_EQ(state.episode_id, 5);
  EXPECT_EQ(state.step_index, 0);
  EXPECT_EQ(state.num_items, 2);
  EXPECT_EQ(h.server.counts().episodes_finished, 1);
  // The new pile is the one a fresh simulator makes from the same seed and episode id.
  PileSim fresh(h.catalog, Harness::configWith(2));
  fresh.reset(h.server.pileSeed(), 5);
  EXPECT_EQ(tx::encodeMessage(tx::toMessage(fresh.state(), 3, Harness::kCatalogHash, state.utime)),
            tx::encodeMessage(state));
}

TEST(SimServer, AfterMaxEpisodesItAnswersResentFinalActionsForAGracePeriodThenStops) {
  SimServerOptions options = serverOptions();
  options.max_episodes = 1;
  Harness h(1, options);
  const std::vector<std::uint8_t> last = h.currentRemoval();
  EXPECT_EQ(h.send(last).outcome, ActionOutcome::Executed);
  EXPECT_TRUE(h.server.finished());
  EXPECT_TRUE(h.outbox.all<deepbin::sim_info_t>().size() == 1u);  // no next episode
  h.outbox.sent.clear();
  EXPECT_EQ(h.send(last).outcome, ActionOutcome::ResultResent);
  ASSERT_EQ(h.outbox.sent.size(), 1u);  // the result only: no state after the end
  EXPECT_TRUE(std::holds_alternative<deepbin::step_result_t>(h.outbox.sent[0]));
  h.now += 2900ms;  // grace: 4 x 0.5 s + 1 s
  EXPECT_TRUE(h.server.tick());
  h.now += 200ms;
  EXPECT_FALSE(h.server.tick());
}

TEST(SimServer, InjectedExplosionEndsThatEpisodeWithPhysicsFailure) {
  SimServerOptions options = serverOptions();
  options.inject_explosions = {{4, 1}};
  Harness h(3, options);
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);
  h.outbox.sent.clear();
  EXPECT_EQ(h.send(h.currentRemoval()).outcome, ActionOutcome::Executed);
  const auto results = h.outbox.all<deepbin::step_result_t>();
  ASSERT_EQ(results.size(), 1u);
  EXPECT_TRUE(results[0].episode_done);
  EXPECT_EQ(tx::terminationFromCode(results[0].termination), Termination::PhysicsFailure);
  EXPECT_EQ(h.sim.state().episode_id, 5);  // the next episode started
}

}  // namespace
}  // namespace deepbin::sim_service
