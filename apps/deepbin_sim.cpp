// deepbin_sim: serves one PileSim over LCM. The protocol (reset -> PILE_STATE -> ACTION for this
// worker, current episode and step -> step -> STEP_RESULT -> next PILE_STATE; stale, foreign or
// malformed actions ignored or rejected, silence re-publishes the state) is SimServer's
// (sim_service/); this file parses the command line and the config, and wires it to LCM.
// `--replay LOG` instead re-executes a recorded run and checks it bit for bit (no network).
// `--inject-explosion EPISODE:STEP` (tests only) makes the physics blow up before that step.
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "files/atomic_file.hpp"
#include "log_replay/sim_log_replay.hpp"
#include "sim/pile_sim.hpp"
#include "sim_service/sim_server.hpp"
#include "supervisor/child_channel.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"
#include "transport/process_control.hpp"

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <cstdint>
#include <fstream>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

namespace tx = deepbin::transport;
using deepbin::sim_service::SimServer;
using deepbin::sim_service::SimServerOptions;

struct SimOptions {
  std::string lcm_url;
  bool allow_off_host = false;
  int items = 10;
  std::string replay_log;        // non-empty: re-execute this log instead of serving
  std::optional<std::int64_t> replay_episode;  // with replay_log: only this episode id
  std::string config_path;       // run config file (TOML); empty: every default
  std::string dump_config_path;  // non-empty: write the effective config here and exit
  bool items_given = false, catalog_given = false;  // on the command line
  SimServerOptions server;       // worker id, seed, catalog, timeout, episodes, fault injection
};

/// "EPISODE:STEP" (two non-negative integers) of --inject-explosion; throws naming the text.
std::pair<std::int64_t, int> parseEpisodeStep(const std::string& text) {
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no ':'");
    std::size_t used_episode = 0, used_step = 0;
    const long long episode = std::stoll(text.substr(0, colon), &used_episode);
    const int step = std::stoi(text.substr(colon + 1), &used_step);
    if (used_episode != colon || used_step != text.size() - colon - 1 || episode < 0 || step < 0) {
      throw std::invalid_argument("not two non-negative integers");
    }
    return {episode, step};
  } catch (const std::exception&) {
    throw std::invalid_argument("--inject-explosion '" + text + "': expected EPISODE:STEP (non-negative integers)");
  }
}

/// The command line into `options`; an exit code when the process must stop (--help, bad input).
std::optional<int> parseCommandLine(int argc, char** argv, SimOptions& options) {
  SimServerOptions& server = options.server;
  CLI::App app{"deepbin_sim: serves one pile simulation over LCM"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--worker-id", server.worker_id, "this simulator's worker id")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", server.seed, "base seed; episode piles depend on (seed, worker id, episode id)");
  app.add_option("--catalog", server.catalog_dir, "folder of meshes to import (empty: built-in catalog)");
  app.add_option("--items", options.items, "items per episode")->check(CLI::Range(1, tx::kMaxItems));
  app.add_option("--action-timeout-s", server.action_timeout_s, "re-publish the state after this long without an action")
      ->check(CLI::PositiveNumber);
  app.add_option("--first-episode", server.first_episode, "id of the first episode (default 0); a restarted "
                 "worker may start at a later one (e.g. $(date +%s)) so its episode ids do not repeat")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-episodes", server.max_episodes, "stop after this many episodes (default: unlimited)");
  CLI::Option* replay_option = app.add_option("--replay", options.replay_log, "re-execute the actions of this run.lcmlog from its logged seeds and "
                 "check every pile state bit for bit (no network); --catalog overrides the logged catalog");
  app.add_option("--replay-episode", options.replay_episode, "with --replay: only the episodes with this id (on every "
                 "worker)")
      ->check(CLI::NonNegativeNumber)
      ->needs(replay_option);
  app.add_option("--config", options.config_path, "run config file (TOML, see configs/default.toml; default: every "
                 "default); options given on the command line (--items) override it");
  app.add_option("--dump-config", options.dump_config_path, "write the effective config (file + command line) as "
                 "TOML to this file and exit");
  std::vector<std::string> inject_explosion_texts;
  app.add_option("--inject-explosion", inject_explosion_texts, "FOR TESTS (fault injection): EPISODE:STEP, make the "
                 "physics explode (every item thrown up at 1000x the explosion speed) just before that step, so the "
                 "real detection ends the episode with physics_failure; repeatable");
  CLI11_PARSE(app, argc, argv);
  options.items_given = app.count("--items") > 0;
  options.catalog_given = app.count("--catalog") > 0;
  try {
    for (const std::string& text : inject_explosion_texts) server.inject_explosions.push_back(parseEpisodeStep(text));
  } catch (const std::exception& e) {
    std::cerr << "deepbin_sim: " << e.what() << std::endl;
    return 2;
  }
  return std::nullopt;
}

/// The config file with the command line's overrides; throws (file:line:column) when bad.
deepbin::RunConfig effectiveConfig(const SimOptions& options) {
  deepbin::RunConfig run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
  if (options.items_given) run_config.sim.items_per_episode = options.items;
  run_config.sim.validate();
  return run_config;
}

/// --dump-config: the exit code.
int dumpConfig(const deepbin::RunConfig& run_config, const std::string& path) {
  try {
    const std::string text = deepbin::dumpRunConfig(run_config);
    deepbin::writeFileAtomically(path, text);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_sim --dump-config: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}

/// --replay: the exit code.
int replay(const SimOptions& options, const deepbin::RunConfig& run_config) {
  try {
    const std::optional<std::string> catalog_override =
        options.catalog_given ? std::optional<std::string>(options.server.catalog_dir) : std::nullopt;
    return deepbin::replay::replayLog(options.replay_log, catalog_override, run_config, options.replay_episode);
  } catch (const std::exception& e) {
    spdlog::error("deepbin_sim --replay: {}", e.what());
    return 1;
  }
}

/// The same catalog, config and fit filter as the planner, agent and renderer: item ids agree.
deepbin::Catalog loadCatalog(const std::string& catalog_dir, const deepbin::RunConfig& run_config) {
  deepbin::Catalog catalog = deepbin::loadRunCatalog(catalog_dir, run_config);
  for (const auto& rejected : catalog.rejected) {
    spdlog::warn("catalog item '{}' left out: {}", rejected.name, rejected.reason);
  }
  std::size_t import_warnings = 0;
  for (const auto& item : catalog.items) import_warnings += item.warnings.size();
  if (import_warnings > 0) {
    spdlog::warn("catalog: {} import warnings (implausible URDF masses or inertias replaced); "
                 "deepbin_catalog_tool --catalog {} lists them",
                 import_warnings, catalog_dir);
  }
  return catalog;
}

/// SimServer's messages onto their LCM channels.
class LcmSimOutbox : public deepbin::sim_service::SimOutbox {
 public:
  explicit LcmSimOutbox(lcm::LCM& lcm) : lcm_(lcm) {}
  void publish(const deepbin::sim_info_t& info) override { lcm_.publish(tx::kSimInfoChannel, &info); }
  void publish(const deepbin::pile_state_t& state) override { lcm_.publish(tx::kPileStateChannel, &state); }
  void publish(const deepbin::step_result_t& result) override { lcm_.publish(tx::kStepResultChannel, &result); }

 private:
  lcm::LCM& lcm_;
};

/// An ACTION message's bytes to the server (an LCM subscription handler).
void forwardAction(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/, SimServer* server) {
  server->onAction(rbuf->data, static_cast<std::size_t>(rbuf->data_size));
}

/// Subscribes, announces readiness and serves until a stop signal or max episodes: the exit code.
int serve(const SimOptions& options, const deepbin::RunConfig& run_config) {
  const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
  const deepbin::Catalog catalog = loadCatalog(options.server.catalog_dir, run_config);
  deepbin::PileSim sim(catalog, run_config.sim, run_config.gripper);
  lcm::LCM lcm(url.url);
  if (!lcm.good()) {
    spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
    return 1;
  }
  const std::uint64_t catalog_hash = catalog.hash();
  spdlog::info("worker {}: {} catalog items (hash {:016x}), {} per episode, LCM '{}' (from {})",
               options.server.worker_id, catalog.items.size(), catalog_hash, run_config.sim.items_per_episode, url.url,
               url.source);
  LcmSimOutbox outbox(lcm);
  SimServer server(sim, options.server, catalog_hash, outbox);
  lcm.subscribeFunction(tx::kActionChannel, &forwardAction, &server)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
  deepbin::supervisor::announceReady();  // subscribed: a launcher may start what talks to us
  server.start();
  while (!tx::stopRequested()) {
    lcm.handleTimeout(50);  // short, so a stop signal is seen quickly
    if (!server.tick()) break;
  }
  server.logSummary(tx::stopRequested() ? "signal" : "max episodes");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  SimOptions options;
  if (const std::optional<int> exit_code = parseCommandLine(argc, argv, options)) return *exit_code;
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = effectiveConfig(options);
  } catch (const std::exception& e) {
    std::cerr << "deepbin_sim: " << e.what() << std::endl;
    return 2;
  }
  if (!options.dump_config_path.empty()) return dumpConfig(run_config, options.dump_config_path);
  if (!options.replay_log.empty()) return replay(options, run_config);
  tx::installStopSignalHandlers();
  try {
    return serve(options, run_config);
  } catch (const std::exception& e) {
    spdlog::error("deepbin_sim: {}", e.what());
    return 1;
  }
}
