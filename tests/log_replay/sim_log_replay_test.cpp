// Log replay (deepbin_sim --replay) without processes: a SimServer's run written to an LCM log
// file (its states, results and sim info, and the actions it was sent, a refused one among
// them) replays bit for bit; one flipped bit of a logged pose, a damaged end of the file and a
// changed result are each reported, naming what differs; a replay of one episode looks at it only.
#include "log_replay/sim_log_replay.hpp"

#include "config/run_catalog.hpp"
#include "config/run_config.hpp"
#include "sim_service/sim_server.hpp"

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace deepbin::replay {
namespace {

namespace fs = std::filesystem;
namespace tx = deepbin::transport;
using sim_service::ActionOutcome;
using sim_service::SimServer;
using sim_service::SimServerOptions;

template <class Message>
std::vector<std::uint8_t> rawEncode(const Message& msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  EXPECT_GT(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), 0);
  return bytes;
}

/// A SimServer outbox writing every message to an LCM log file; `flip_state` (episode, step):
/// that state's first coordinate is logged with its lowest bit flipped.
class LogWriter : public sim_service::SimOutbox {
 public:
  LogWriter(const fs::path& path, std::optional<StepKey> flip_state)
      : log_(path.string(), "w"), flip_state_(flip_state) {
    EXPECT_TRUE(log_.good()) << path;
  }
  void publish(const deepbin::sim_info_t& info) override { write(kSimInfoChannel, rawEncode(info)); }
  void publish(const deepbin::pile_state_t& state) override {
    deepbin::pile_state_t logged = state;
    if (flip_state_ == StepKey{state.episode_id, state.step_index}) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &logged.items[0].position_m[0], sizeof bits);
      bits ^= 1;
      std::memcpy(&logged.items[0].position_m[0], &bits, sizeof bits);
    }
    write(tx::kPileStateChannel, rawEncode(logged));
  }
  void publish(const deepbin::step_result_t& result) override { write(tx::kStepResultChannel, rawEncode(result)); }
  void write(const std::string& channel, std::vector<std::uint8_t> bytes) {
    lcm::LogEvent event;
    event.eventnum = events_;
    event.timestamp = 1000 * ++events_;
    event.channel = channel;
    event.datalen = static_cast<std::int32_t>(bytes.size());
    event.data = bytes.data();
    ASSERT_EQ(log_.writeEvent(&event), 0);
  }

 private:
  lcm::LogFile log_;
  std::optional<StepKey> flip_state_;
  std::int64_t events_ = 0;
};

class LogReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("deepbin_log_replay_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    config_.sim.items_per_episode = 2;
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Two episodes of worker 2 served and logged: each step an action for an item not in the
  /// pile (refused), then the removal of the first item, sent twice (the second is a re-send).
  fs::path recordRun(const std::string& name, std::optional<StepKey> flip_state = std::nullopt) {
    const fs::path path = dir_ / name;
    const Catalog catalog = loadRunCatalog("", config_);
    PileSim sim(catalog, config_.sim, config_.gripper);
    SimServerOptions options;
    options.worker_id = 2;
    options.seed = 99;
    options.max_episodes = 2;
    LogWriter log(path, flip_state);
    SimServer server(sim, options, catalog.hash(), log);
    server.start();
    while (!server.finished()) {
      const PileState& state = server.state();
      const tx::MessageHeader header{0, 2, state.episode_id, state.step_index};
      GraspAction absent;
      absent.kind = GraspAction::Kind::OracleRemove;
      for (int id = 0; id < static_cast<int>(catalog.items.size()); ++id) {
        bool in_pile = false;
        for (const ItemPose& item : state.items) in_pile = in_pile || item.item_id == id;
        if (!in_pile) absent.item_id = id;
      }
      GraspAction removal = absent;
      removal.item_id = state.items.at(0).item_id;
      const std::vector<std::uint8_t> refused = tx::encodeMessage(tx::toMessage(absent, header));
      const std::vector<std::uint8_t> executed = tx::encodeMessage(tx::toMessage(removal, header));
      log.write(tx::kActionChannel, refused);
      EXPECT_EQ(server.onAction(refused.data(), refused.size()).outcome, ActionOutcome::Invalid);
      for (int copy = 0; copy < 2; ++copy) {
        log.write(tx::kActionChannel, executed);
        EXPECT_NE(server.onAction(executed.data(), executed.size()).outcome, ActionOutcome::Invalid);
      }
    }
    EXPECT_EQ(server.counts().episodes_finished, 2);
    return path;
  }

  fs::path dir_;
  RunConfig config_;
};

TEST_F(LogReplay, ARecordedRunReplaysBitForBit) {
  const fs::path log = recordRun("run.lcmlog");
  const LoggedRun run = readLog(log.string());
  EXPECT_FALSE(run.truncated) << run.truncation;
  ASSERT_EQ(run.workers.size(), 1u);
  const LoggedWorker& worker = run.workers.at(2);
  ASSERT_TRUE(worker.info.has_value());
  EXPECT_EQ(worker.info->base_seed, 99);
  EXPECT_EQ(worker.states.size(), 4u);  // 2 episodes x 2 steps
  EXPECT_EQ(worker.duplicate_states, 3);  // re-sends answered before the end re-publish the state
  EXPECT_EQ(worker.actions.at({0, 0}).size(), 3u);
  EXPECT_EQ(replayLog(log.string(), std::nullopt, config_), 0);
}

TEST_F(LogReplay, OneFlippedBitOfALoggedPoseIsTheMismatch) {
  const fs::path log = recordRun("flipped.lcmlog", StepKey{1, 1});
  EXPECT_EQ(replayLog(log.string(), std::nullopt, config_), 1);
  const LoggedRun flipped = readLog(log.string());
  const LoggedRun clean = readLog(recordRun("clean.lcmlog").string());
  const deepbin::pile_state_t& bad = flipped.workers.at(2).states.at({1, 1});
  const deepbin::pile_state_t& good = clean.workers.at(2).states.at({1, 1});
  try {
    comparePileStates(bad, good);
    ADD_FAILURE() << "no mismatch reported";
  } catch (const ReplayMismatch& e) {
    EXPECT_NE(std::string(e.what()).find("worker 2 episode 1 step 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("position_m[0]"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(comparePileStates(clean.workers.at(2).states.at({0, 1}), flipped.workers.at(2).states.at({0, 1})));
}

TEST_F(LogReplay, OnlyTheChosenEpisodeIsReplayed) {
  const fs::path log = recordRun("flipped.lcmlog", StepKey{1, 1});
  EXPECT_EQ(replayLog(log.string(), std::nullopt, config_, 0), 0);  // episode 1's flipped bit is not looked at
  EXPECT_EQ(replayLog(log.string(), std::nullopt, config_, 1), 1);
  const fs::path clean = recordRun("clean.lcmlog");
  EXPECT_EQ(replayLog(clean.string(), std::nullopt, config_, 1), 0);  // a later episode alone, from its own seed
  EXPECT_EQ(replayLog(clean.string(), std::nullopt, config_, 2), 1);  // no episode 2 in the log
}

TEST_F(LogReplay, ADamagedEndIsReportedAndFailsTheReplay) {
  const fs::path log = recordRun("cut.lcmlog");
  fs::resize_file(log, fs::file_size(log) - 7);
  const LoggedRun run = readLog(log.string());
  EXPECT_TRUE(run.truncated);
  EXPECT_NE(run.truncation.find("truncated or damaged"), std::string::npos) << run.truncation;
  EXPECT_EQ(replayLog(log.string(), std::nullopt, config_), 1);
  EXPECT_THROW(readLog((dir_ / "missing.lcmlog").string()), std::runtime_error);
}

TEST_F(LogReplay, AChangedStepResultFieldIsNamed) {
  const LoggedRun run = readLog(recordRun("run.lcmlog").string());
  const deepbin::step_result_t& logged = run.workers.at(2).results.at({0, 0});
  deepbin::step_result_t changed = logged;
  changed.reward += 1.0;
  try {
    compareResults(logged, changed);
    ADD_FAILURE() << "no mismatch reported";
  } catch (const ReplayMismatch& e) {
    EXPECT_NE(std::string(e.what()).find("field reward"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(compareResults(logged, logged));
}

}  // namespace
}  // namespace deepbin::replay
