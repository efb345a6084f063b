// End to end with real processes: deepbin_sim and deepbin_agent on an isolated multicast
// port run a few episodes; the summary and the CSV agree with each other and with the MDP.
// The agent's protocol against a scripted simulator, and through a lossy relay. Also: an
// agent that never hears a simulator fails with a clear error and a non-zero exit.
#include "apps/process_harness.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <chrono>
#include <csignal>
#include <deque>
#include <functional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

namespace {

using namespace deepbin::test_harness;


struct TempDir {
  std::filesystem::path path = std::filesystem::temp_directory_path() /
                               ("deepbin_agent_test_" + std::to_string(::getpid()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
};

TEST(AgentProcess, OracleEpisodesAgainstARealSimulator) {
  ASSERT_TRUE(std::filesystem::exists(kApps + "deepbin_sim")) << "build app_deepbin_sim first";
  ASSERT_TRUE(std::filesystem::exists(kApps + "deepbin_agent")) << "build app_deepbin_agent first";
  TempDir dir;
  const std::string url = isolatedUrl(1);
  const std::string out = (dir.path / "out").string();
  const pid_t sim = spawn({kApps + "deepbin_sim", "--lcm-url", url, "--seed", "4", "--items", "5"},
                          (dir.path / "sim.log").string());
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "highest", "--episodes", "3",
                             "--seed", "4", "--out", out, "--first-state-timeout-s", "60"},
                            (dir.path / "agent.log").string());
  const int agent_code = waitExitCode(agent);
  ::kill(sim, SIGTERM);
  EXPECT_EQ(waitExitCode(sim), 0) << readFile(dir.path / "sim.log");
  ASSERT_EQ(agent_code, 0) << readFile(dir.path / "agent.log");

  const nlohmann::json s = nlohmann::json::parse(readFile(out + "/summary.json"));
  EXPECT_EQ(s["policy"], "highest");
  EXPECT_EQ(s["episodes"], 3);
  EXPECT_EQ(s["lcm_url"], deepbin::transport::withDefaultReceiveBuffer(url));  // the URL opened
  EXPECT_EQ(s["seed"], 4);
  EXPECT_EQ(s["catalog_hash"].get<std::string>().size(), 16u);
  // At most 5 items: each is removed (+1) or falls out (-10).
  const double removed = s["removed_per_episode"], extraneous = s["extraneous_per_episode"];
  EXPECT_LE(removed + extraneous, 5.0 + 1e-12);
  EXPECT_NEAR(s["mean_undiscounted"].get<double>(), removed - 10.0 * extraneous, 1e-9);
  EXPECT_LE(s["mean_return"].get<double>(), (1 - std::pow(0.9, 5)) / 0.1 + 1e-9);  // all 5 removed, discounted

  // The CSV has one row per episode, consecutive episode ids, and the same mean.
  std::istringstream csv(readFile(out + "/episodes.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("episode_id,", 0), 0u);
  double sum_return = 0.0;
  int rows = 0;
  long first_id = -1;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    ASSERT_EQ(cells.size(), 18u) << line;  // seed and worker_id before wall_s
    if (first_id < 0) first_id = std::stol(cells[0]);
    EXPECT_EQ(std::stol(cells[0]), first_id + rows);
    sum_return += std::stod(cells[2]);
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  EXPECT_NEAR(sum_return / 3.0, s["mean_return"].get<double>(), 1e-9);
}

// The test plays the simulator: the agent must ignore foreign and mid-episode states, re-send
// its action when no result comes, count a duplicated result once, and write the summary.
struct ActionListener {
  std::deque<deepbin::grasp_action_t> actions;
  void onAction(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto d = deepbin::transport::decodeMessage<deepbin::grasp_action_t>(rbuf->data, rbuf->data_size);
    if (d) actions.push_back(*d.message);
  }
};

deepbin::pile_state_t scriptedState(int worker, std::int64_t episode, int step, const std::vector<std::pair<int, double>>& id_z) {
  deepbin::PileState state;
  state.episode_id = episode;
  state.step_index = step;
  for (const auto& [id, z] : id_z) {
    deepbin::ItemPose pose;
    pose.item_id = id;
    pose.position_m.z() = z;
    state.items.push_back(pose);
  }
  return deepbin::transport::toMessage(state, worker, 0x1234, deepbin::transport::nowUtime());
}

deepbin::step_result_t scriptedResult(int worker, std::int64_t episode, int step, int removed_id, bool done) {
  deepbin::StepResult r;
  r.action_kind = deepbin::GraspAction::Kind::OracleRemove;
  r.target_item_id = removed_id;
  r.grasp_succeeded = true;
  r.removed_ids = {removed_id};
  r.reward = 1.0;
  r.done = done;
  r.termination = done ? deepbin::Termination::CrateEmpty : deepbin::Termination::NotDone;
  return deepbin::transport::toMessage(r, {deepbin::transport::nowUtime(), worker, episode, step}, 0.0);
}

TEST(AgentProcess, ResendsOnSilenceIgnoresForeignAndDuplicateMessages) {
  namespace tx = deepbin::transport;
  ASSERT_TRUE(std::filesystem::exists(kApps + "deepbin_agent"));
  TempDir dir;
  const std::string url = isolatedUrl(3);
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  ActionListener listener;
  lcm.subscribe(tx::kActionChannel, &ActionListener::onAction, &listener);
  const std::string out = (dir.path / "out").string();
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", url, "--policy", "lowest", "--episodes", "1",
                             "--worker-id", "2", "--timeout-s", "0.3", "--out", out},
                            (dir.path / "agent.log").string());
  auto pumpFor = [&](double seconds, const std::function<bool()>& done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      if (done()) return true;
      lcm.handleTimeout(10);
    }
    return done();
  };
  auto publishState = [&](const deepbin::pile_state_t& m) { lcm.publish(tx::kPileStateChannel, &m); };

  // Until the agent answers: a foreign worker's state and a mid-episode state (both to be
  // ignored), then the start of episode 4, repeated as the simulator would.
  bool answered = false;
  for (int i = 0; i < 100 && !answered; ++i) {
    publishState(scriptedState(5, 0, 0, {{1, 0.01}}));
    publishState(scriptedState(2, 3, 2, {{1, 0.01}}));
    publishState(scriptedState(2, 4, 0, {{7, 0.05}, {3, 0.02}}));
    answered = pumpFor(0.2, [&] { return !listener.actions.empty(); });
  }
  ASSERT_TRUE(answered) << readFile(dir.path / "agent.log");
  for (const auto& a : listener.actions) {
    EXPECT_EQ(a.worker_id, 2);
    EXPECT_EQ(a.episode_id, 4);
    EXPECT_EQ(a.step_index, 0);
    EXPECT_EQ(a.grasp.item_id, 3);  // the lowest item
    EXPECT_EQ(int{a.kind}, int{deepbin::grasp_action_t::ORACLE_REMOVE});
  }
  // Silence: the agent re-sends the same action.
  listener.actions.clear();
  ASSERT_TRUE(pumpFor(5.0, [&] { return !listener.actions.empty(); })) << "no re-send";
  EXPECT_EQ(listener.actions.front().step_index, 0);
  EXPECT_EQ(listener.actions.front().grasp.item_id, 3);

  // The result (twice), then the next state: one action for step 1.
  const deepbin::step_result_t r0 = scriptedResult(2, 4, 0, 3, false);
  lcm.publish(tx::kStepResultChannel, &r0);
  lcm.publish(tx::kStepResultChannel, &r0);
  listener.actions.clear();
  publishState(scriptedState(2, 4, 1, {{7, 0.05}}));
  ASSERT_TRUE(pumpFor(5.0, [&] {
    for (const auto& a : listener.actions) if (a.step_index == 1) return true;
    return false;
  }));
  const deepbin::step_result_t r1 = scriptedResult(2, 4, 1, 7, true);
  for (int i = 0; i < 3; ++i) lcm.publish(tx::kStepResultChannel, &r1);
  ASSERT_EQ(waitExitCode(agent), 0) << readFile(dir.path / "agent.log");

  const nlohmann::json s = nlohmann::json::parse(readFile(out + "/summary.json"));
  EXPECT_EQ(s["episodes"], 1);
  EXPECT_EQ(s["steps"], 2);  // the duplicated results counted once
  EXPECT_EQ(s["grasp_attempts"], 2);
  EXPECT_NEAR(s["mean_return"].get<double>(), 1.0 + 0.9 * 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(s["mean_undiscounted"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(s["removed_per_episode"].get<double>(), 2.0);
  EXPECT_EQ(s["catalog_hash"], "0000000000001234");
  EXPECT_TRUE(s["ci95"].is_null());  // one episode: no interval
}

// Relays messages between an agent-side and a simulator-side LCM URL, dropping each with
// probability `drop` (an owned, seeded generator): a lossy network in the test.
class LossyRelay {
 public:
  LossyRelay(const std::string& agent_url, const std::string& sim_url, double drop, std::uint64_t seed)
      : agent_side_(agent_url), sim_side_(sim_url), drop_(drop), rng_(seed) {
    namespace tx = deepbin::transport;
    agent_side_.subscribe(tx::kActionChannel, &LossyRelay::toSim, this);
    sim_side_.subscribe(tx::kPileStateChannel, &LossyRelay::toAgent, this);
    sim_side_.subscribe(tx::kStepResultChannel, &LossyRelay::toAgent, this);
  }
  bool good() { return agent_side_.good() && sim_side_.good(); }
  /// Relays until `pid` exits or `timeout_s`; returns the exit code, or -1 on timeout.
  int runUntilExit(pid_t pid, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      pollfd fds[2] = {{agent_side_.getFileno(), POLLIN, 0}, {sim_side_.getFileno(), POLLIN, 0}};
      if (::poll(fds, 2, 20) > 0) {
        if (fds[0].revents & POLLIN) agent_side_.handle();
        if (fds[1].revents & POLLIN) sim_side_.handle();
      }
      int status = 0;
      if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    return -1;
  }
  int dropped = 0, relayed = 0;

 private:
  bool keep() {
    const bool k = std::uniform_real_distribution<double>(0.0, 1.0)(rng_) >= drop_;
    (k ? relayed : dropped) += 1;
    return k;
  }
  void toSim(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    if (keep()) sim_side_.publish(channel, rbuf->data, rbuf->data_size);
  }
  void toAgent(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    if (keep()) agent_side_.publish(channel, rbuf->data, rbuf->data_size);
  }
  lcm::LCM agent_side_, sim_side_;
  double drop_;
  std::mt19937_64 rng_;
};

// Runs sim + agent through a relay with the given loss; returns the episodes.csv rows
// without the wall-time column.
std::vector<std::string> episodesThroughRelay(const TempDir& dir, const std::string& name, double drop, int offset) {
  const std::string agent_url = isolatedUrl(offset), sim_url = isolatedUrl(offset + 1);
  LossyRelay relay(agent_url, sim_url, drop, 99);
  EXPECT_TRUE(relay.good());
  const std::string out = (dir.path / name).string();
  const pid_t sim = spawn({kApps + "deepbin_sim", "--lcm-url", sim_url, "--seed", "21", "--items", "4",
                           "--action-timeout-s", "0.2"},
                          (dir.path / (name + "_sim.log")).string());
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", agent_url, "--policy", "lowest", "--episodes", "3",
                             "--timeout-s", "0.2", "--out", out},
                            (dir.path / (name + "_agent.log")).string());
  const int agent_code = relay.runUntilExit(agent, 120.0);
  if (agent_code < 0) ::kill(agent, SIGKILL);
  ::kill(sim, SIGTERM);
  EXPECT_EQ(waitExitCode(sim), 0);
  EXPECT_EQ(agent_code, 0) << readFile(dir.path / (name + "_agent.log"));
  if (drop > 0) {
    EXPECT_GT(relay.dropped, 0);
  }
  std::printf("%s: relayed %d, dropped %d messages\n", name.c_str(), relay.relayed, relay.dropped);
  std::vector<std::string> rows;
  std::istringstream csv(readFile(out + "/episodes.csv"));
  for (std::string line; std::getline(csv, line);) rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

TEST(AgentProcess, LossyNetworkGivesTheSameEpisodesAsALosslessOne) {
  ASSERT_TRUE(std::filesystem::exists(kApps + "deepbin_sim"));
  ASSERT_TRUE(std::filesystem::exists(kApps + "deepbin_agent"));
  TempDir dir;
  const std::vector<std::string> lossless = episodesThroughRelay(dir, "lossless", 0.0, 4);
  const std::vector<std::string> lossy = episodesThroughRelay(dir, "lossy", 0.25, 6);
  ASSERT_EQ(lossless.size(), 4u);  // header + 3 episodes
  EXPECT_EQ(lossy, lossless);      // same seed, same oracle: identical episodes despite the loss
}

TEST(AgentProcess, NoSimulatorGivesAClearErrorAndNonZeroExit) {
  ASSERT_TRUE(std::filesystem::exists(kApps + "deepbin_agent"));
  TempDir dir;
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", isolatedUrl(2), "--policy", "lowest",
                             "--episodes", "1", "--out", (dir.path / "out").string(), "--first-state-timeout-s", "0.5"},
                            (dir.path / "agent.log").string());
  EXPECT_NE(waitExitCode(agent), 0);
  EXPECT_NE(readFile(dir.path / "agent.log").find("no pile state"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir.path / "out" / "summary.json"));
}

TEST(AgentProcess, OffHostUrlIsRefused) {
  TempDir dir;
  const pid_t agent = spawn({kApps + "deepbin_agent", "--lcm-url", "udpm://239.255.76.67:7667?ttl=1", "--out",
                             (dir.path / "out").string()},
                            (dir.path / "agent.log").string());
  EXPECT_EQ(waitExitCode(agent), 1);
  EXPECT_NE(readFile(dir.path / "agent.log").find("ttl=1"), std::string::npos);
}

}  // namespace
