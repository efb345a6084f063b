// deepbin_planner: serves collision-free grasp candidates over LCM. Pipeline: PILE_STATE ->
// decode + validate (rejects logged, rate-limited) -> CandidatePlanner::plan -> CANDIDATES
// with the state's worker, episode and step ids. A re-sent state gets the same reply.
#include "transport/process_control.hpp"
#include "supervisor/child_channel.hpp"
#include "supervisor/exit_stats.hpp"
#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "graspdb/grasp_database.hpp"
#include "gripper/gripper.hpp"
#include "planner/candidate_planner.hpp"
#include "sim/sim_config.hpp"
#include "transport/lcm_url.hpp"
#include "transport/messages.hpp"

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <iostream>
#include <csignal>
#include <cstdint>
#include <map>
#include <optional>

namespace {

using Clock = std::chrono::steady_clock;
namespace tx = deepbin::transport;


using deepbin::transport::RateLimitedLog;

struct PlannerOptions {
  std::string lcm_url;
  bool allow_off_host = false;
  std::string catalog_dir;
  int worker_id = -1;  // < 0: answer every worker
  std::string mode = "heuristic";
  std::string graspdb_cache;  // empty: build in memory, no cache file
  int threads = 0;
  int min_candidates = deepbin::PlannerConfig{}.min_candidates;
  double max_tilt_deg = deepbin::PlannerConfig{}.max_axis_tilt_rad * 180.0 / M_PI;
  double approach_distance_m = 0.0;  // used only when --approach-distance is given
  std::string config_path;  // run config file (TOML); empty: every default
};

class PlannerServer {
 public:
  PlannerServer(lcm::LCM& lcm, deepbin::CandidatePlanner& planner, deepbin::SearchMode mode, int worker_filter,
                int catalog_size, std::uint64_t catalog_hash)
      : lcm_(lcm), planner_(planner), mode_(mode), worker_filter_(worker_filter), catalog_hash_(catalog_hash) {
    limits_.catalog_size = catalog_size;
    lcm_.subscribe(tx::kPileStateChannel, &PlannerServer::onPileState, this)->setQueueCapacity(tx::kSubscriptionQueueCapacity);
  }

  int run() {
    const auto run_started = Clock::now();
    while (!tx::stopRequested()) lcm_.handleTimeout(50);  // short, so a stop signal is seen quickly
    const double wall_s = std::chrono::duration<double>(Clock::now() - run_started).count();
    std::sort(plan_ms_.begin(), plan_ms_.end());
    const double median_ms = plan_ms_.empty() ? 0.0 : plan_ms_[plan_ms_.size() / 2];
    spdlog::info("stopping (signal): {} states planned (median {:.3f} ms of the last ones), {} re-sent states answered from cache",
                 planned_, median_ms, answered_from_cache_);
    for (const auto& [kind, n] : log_.counts()) spdlog::info("{} x {}", n, kind);
    spdlog::info("busy: busy_s={:.3f} wall_s={:.3f} busy_fraction={:.3f} cpu_s={:.3f} states={}", busy_s_, wall_s,
                 wall_s > 0 ? busy_s_ / wall_s : 0.0, static_cast<double>(std::clock()) / CLOCKS_PER_SEC,
                 planned_ + answered_from_cache_);
    deepbin::supervisor::ExitStats stats{"deepbin_planner", wall_s, busy_s_, deepbin::supervisor::processCpuSeconds(), {},
                                         {{"states_planned", static_cast<std::int64_t>(planned_)},
                                          {"answered_from_cache", static_cast<std::int64_t>(answered_from_cache_)}}};
    for (const auto& [kind, n] : log_.counts()) stats.counts[kind] = static_cast<std::int64_t>(n);
    deepbin::supervisor::writeExitStats(stats);  // (DEEPBIN_STATS_FILE: the launcher's benchmarks read it)
    return 0;
  }

 private:
  struct LastReply {
    std::int64_t episode_id = 0;
    int step_index = 0;
    std::uint64_t state_seed = 0;
    deepbin::grasp_candidates_t reply;
  };

  void onPileState(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    const auto handler_started = Clock::now();
    struct AddBusy {  // handler time, also on early returns
      double& busy_s;
      Clock::time_point started;
      ~AddBusy() { busy_s += std::chrono::duration<double>(Clock::now() - started).count(); }
    } add_busy{busy_s_, handler_started};
    tx::Decoded<deepbin::pile_state_t> decoded =
        tx::decodeMessage<deepbin::pile_state_t>(rbuf->data, rbuf->data_size, limits_);
    if (!decoded) {
      log_.warn("malformed pile state rejected", decoded.error);
      return;
    }
    const deepbin::pile_state_t& msg = *decoded.message;
    if (worker_filter_ >= 0 && msg.worker_id != worker_filter_) {
      log_.note("pile state of another worker ignored");
      return;
    }
    if (static_cast<std::uint64_t>(msg.catalog_hash) != catalog_hash_) {
      log_.warn("pile state for another catalog rejected",
                fmt::format("worker {} episode {} step {}: catalog_hash {:016x}, ours {:016x}", msg.worker_id,
                            msg.episode_id, msg.step_index, static_cast<std::uint64_t>(msg.catalog_hash),
                            catalog_hash_));
      return;
    }
    try {
      const deepbin::PileState state = tx::fromMessage(msg, limits_);
      const std::uint64_t seed = deepbin::CandidatePlanner::stateSeed(state, 0);
      auto cached = last_reply_.find(msg.worker_id);
      if (cached != last_reply_.end() && cached->second.episode_id == msg.episode_id &&
          cached->second.step_index == msg.step_index && cached->second.state_seed == seed) {
        ++answered_from_cache_;
        cached->second.reply.utime = tx::nowUtime();
        lcm_.publish(tx::kCandidatesChannel, &cached->second.reply);
        return;
      }
      const auto started = Clock::now();
      const std::vector<deepbin::Candidate> candidates = planner_.plan(state, mode_);
      // (The last kPlanTimesKept only: a planner serving for days must not grow with every state.)
      const double plan_ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
      if (plan_ms_.size() < kPlanTimesKept) {
        plan_ms_.push_back(plan_ms);
      } else {
        plan_ms_[static_cast<std::size_t>(planned_) % kPlanTimesKept] = plan_ms;
      }
      ++planned_;
      std::vector<tx::PlannedGrasp> planned;
      planned.reserve(candidates.size());
      for (const deepbin::Candidate& c : candidates) {
        if (planned.size() == static_cast<std::size_t>(tx::kMaxCandidates)) break;
        planned.push_back(tx::PlannedGrasp{c.action, c.grasp_index});
      }
      const tx::MessageHeader header{tx::nowUtime(), msg.worker_id, msg.episode_id, msg.step_index};
      LastReply reply{msg.episode_id, msg.step_index, seed, tx::toMessage(planned, header)};
      lcm_.publish(tx::kCandidatesChannel, &reply.reply);
      if (last_reply_.size() >= kRepliesKept && last_reply_.find(msg.worker_id) == last_reply_.end()) {
        // (junk worker ids must not grow the cache without bound: forget the lowest id's reply)
        last_reply_.erase(last_reply_.begin());
      }
      last_reply_[msg.worker_id] = std::move(reply);
    } catch (const std::exception& e) {
      log_.warn("pile state rejected",
                fmt::format("worker {} episode {} step {}: {}", msg.worker_id, msg.episode_id, msg.step_index,
                            e.what()));
    }
  }

  lcm::LCM& lcm_;
  deepbin::CandidatePlanner& planner_;
  deepbin::SearchMode mode_;
  int worker_filter_;
  std::uint64_t catalog_hash_;
  tx::ValidationLimits limits_;
  RateLimitedLog log_;
  std::map<int, LastReply> last_reply_;  // per worker, at most kRepliesKept workers
  static constexpr std::size_t kRepliesKept = 1024;
  static constexpr std::size_t kPlanTimesKept = 10000;
  std::vector<double> plan_ms_;  // planning times [ms] of the last kPlanTimesKept states (for the median)
  double busy_s_ = 0.0;  // wall time in the state handler (decode, plan, publish) [s]
  std::uint64_t planned_ = 0, answered_from_cache_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  PlannerOptions options;
  CLI::App app{"deepbin_planner: collision-free top-down grasp candidates for pile states over LCM"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)");
  app.add_flag("--allow-off-host", options.allow_off_host, "accept a udpm URL with ttl != 0 (traffic may leave this host)");
  app.add_option("--catalog", options.catalog_dir, "folder of meshes to import (empty: built-in catalog)");
  app.add_option("--worker-id", options.worker_id, "answer only this worker's states (default: every worker)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--mode", options.mode, "candidate search")->check(CLI::IsMember({"heuristic", "exhaustive"}));
  app.add_option("--graspdb-cache", options.graspdb_cache,
                 "grasp database cache file, reused when valid, (re)built otherwise (default: build in memory)");
  app.add_option("--threads", options.threads, "threads for building the grasp database (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--min-candidates", options.min_candidates, "heuristic: stop after the first pass with this many")
      ->check(CLI::Range(0, tx::kMaxCandidates));
  app.add_option("--max-tilt-deg", options.max_tilt_deg, "largest jaw-axis angle from horizontal [deg]")
      ->check(CLI::Range(0.0, 90.0));
  app.add_option("--approach-distance", options.approach_distance_m,
                 "approach sweep length above the grasp [m], Dex-Net-like (default: full sweep from above the rim)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--config", options.config_path, "run config file (TOML, see configs/default.toml; default: every "
                 "default); --min-candidates and --max-tilt-deg override it when given");
  CLI11_PARSE(app, argc, argv);
  // A bad config file stops us before anything starts: its error (file:line:column) and exit code 2.
  deepbin::RunConfig run_config;
  try {
    run_config = deepbin::loadRunConfigOrDefaults(options.config_path);
    if (app.count("--min-candidates")) run_config.planner.min_candidates = options.min_candidates;
    if (app.count("--max-tilt-deg")) run_config.planner.max_axis_tilt_rad = options.max_tilt_deg * M_PI / 180.0;
    if (app.count("--approach-distance")) run_config.planner.check.approach_distance_m = options.approach_distance_m;
    run_config.planner.validate();
  } catch (const std::exception& e) {
    std::cerr << "deepbin_planner: " << e.what() << std::endl;
    return 2;
  }

  tx::installStopSignalHandlers();
  try {
    const tx::ResolvedLcmUrl url = tx::resolveLcmUrl(options.lcm_url, options.allow_off_host);
    const deepbin::SimConfig& sim_config = run_config.sim;  // the crate the simulator uses
    const deepbin::ParallelJawGripper& gripper = run_config.gripper;
    // Same catalog and fit filter as the simulator, so item ids (catalog indices) agree.
    deepbin::Catalog catalog = deepbin::loadRunCatalog(options.catalog_dir, run_config);

    const auto build_started = Clock::now();
    deepbin::GraspDatabaseOrigin origin{true, "no cache file given"};
    const deepbin::GraspSamplingParams& sampling = run_config.grasps;
    const deepbin::GraspDatabase database =
        options.graspdb_cache.empty()
            ? deepbin::buildGraspDatabase(catalog, gripper, sampling, options.threads)
            : deepbin::loadOrBuildGraspDatabase(options.graspdb_cache, catalog, gripper, sampling, options.threads,
                                                &origin);
    spdlog::info("grasp database: {} items, {} in {:.2f} s ({})", database.items.size(),
                 origin.rebuilt ? "built" : "loaded", std::chrono::duration<double>(Clock::now() - build_started).count(),
                 origin.rebuilt ? origin.reason : options.graspdb_cache);

    const deepbin::PlannerConfig& config = run_config.planner;
    deepbin::CandidatePlanner planner(catalog, database, gripper, sim_config.crate, config);
    const deepbin::SearchMode mode =
        options.mode == "exhaustive" ? deepbin::SearchMode::Exhaustive : deepbin::SearchMode::Heuristic;

    lcm::LCM lcm(url.url);
    if (!lcm.good()) {
      spdlog::error("cannot open LCM at '{}' (from {})", url.url, url.source);
      return 1;
    }
    const std::uint64_t catalog_hash = catalog.hash();
    spdlog::info("{} catalog items (hash {:016x}), mode {}, worker {}, LCM '{}' (from {})", catalog.items.size(),
                 catalog_hash, options.mode, options.worker_id < 0 ? std::string("any") : std::to_string(options.worker_id),
                 url.url, url.source);
    PlannerServer server(lcm, planner, mode, options.worker_id, static_cast<int>(catalog.items.size()), catalog_hash);
    deepbin::supervisor::announceReady();  // database loaded and subscribed: it serves
    return server.run();
  } catch (const std::exception& e) {
    spdlog::error("deepbin_planner: {}", e.what());
    return 1;
  }
}
