// deepbin_sim --replay (implementation): reads a run.lcmlog (lcm::LogFile, no network), re-executes every
// episode from its logged seed with the logged actions, and compares each pile state and
// step result with the logged one bit for bit; reports the first mismatch.
#include "log_replay/sim_log_replay.hpp"

#include "catalog/catalog.hpp"
#include "config/run_catalog.hpp"
#include "config/run_config.hpp"
#include "sim/pile_sim.hpp"
#include "transport/messages.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>

namespace deepbin::replay {

namespace tx = deepbin::transport;

namespace {
bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

LoggedRun readLog(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw std::runtime_error(fmt::format("log '{}' is not a file", path));
  const auto file_size = static_cast<long>(std::filesystem::file_size(path));
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error(fmt::format("cannot open log '{}'", path));
  LoggedRun run;
  long complete_bytes = 0;  // end of the last complete event
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    complete_bytes = std::ftell(log.getFilePtr());
    ++run.events;
    const void* data = event->data;
    const auto size = static_cast<std::size_t>(event->datalen);
    auto header_of = [&](const auto& m) { return StepKey{m.episode_id, m.step_index}; };
    if (event->channel == kSimInfoChannel) {
      auto d = tx::decodeMessage<deepbin::sim_info_t>(data, size);
      if (!d) { ++run.undecodable; continue; }
      run.workers[d.message->worker_id].info = *d.message;
    } else if (event->channel == tx::kPileStateChannel) {
      auto d = tx::decodeMessage<deepbin::pile_state_t>(data, size);
      if (!d) { ++run.undecodable; continue; }
      LoggedWorker& w = run.workers[d.message->worker_id];
      if (!w.states.emplace(header_of(*d.message), *d.message).second) ++w.duplicate_states;
    } else if (event->channel == tx::kActionChannel) {
      auto d = tx::decodeMessage<deepbin::grasp_action_t>(data, size);
      if (!d) { ++run.undecodable; continue; }
      run.workers[d.message->worker_id].actions[header_of(*d.message)].push_back(*d.message);
    } else if (event->channel == tx::kStepResultChannel) {
      auto d = tx::decodeMessage<deepbin::step_result_t>(data, size);
      if (!d) { ++run.undecodable; continue; }
      run.workers[d.message->worker_id].results.emplace(header_of(*d.message), *d.message);
    }
  }
  if (complete_bytes != file_size) {
    run.truncated = true;
    run.truncation = fmt::format("log '{}' is truncated or damaged: its last complete event ends at byte {} of {} "
                                 "({} bytes that are not a complete event)",
                                 path, complete_bytes, file_size, file_size - complete_bytes);
  }
  return run;
}

void comparePileStates(const deepbin::pile_state_t& logged, const deepbin::pile_state_t& replayed) {
  const std::string where = fmt::format("worker {} episode {} step {}", logged.worker_id, logged.episode_id, logged.step_index);
  if (logged.num_items != replayed.num_items) {
    throw ReplayMismatch(fmt::format("{}: field num_items: logged {}, replayed {}", where, logged.num_items, replayed.num_items));
  }
  for (int i = 0; i < logged.num_items; ++i) {
    const auto& a = logged.items[static_cast<std::size_t>(i)];
    const auto& b = replayed.items[static_cast<std::size_t>(i)];
    if (a.item_id != b.item_id) {
      throw ReplayMismatch(fmt::format("{} slot {}: field item_id: logged {}, replayed {}", where, i, a.item_id, b.item_id));
    }
    for (int k = 0; k < 3; ++k) {
      if (!sameBits(a.position_m[k], b.position_m[k])) {
        throw ReplayMismatch(fmt::format("{} item {} (slot {}): field position_m[{}]: logged {:.17g}, replayed {:.17g}",
                                         where, a.item_id, i, k, a.position_m[k], b.position_m[k]));
      }
    }
    for (int k = 0; k < 4; ++k) {
      if (!sameBits(a.orientation_wxyz[k], b.orientation_wxyz[k])) {
        throw ReplayMismatch(fmt::format("{} item {} (slot {}): field orientation_wxyz[{}]: logged {:.17g}, replayed {:.17g}",
                                         where, a.item_id, i, k, a.orientation_wxyz[k], b.orientation_wxyz[k]));
      }
    }
  }
}

void compareResults(const deepbin::step_result_t& logged, const deepbin::step_result_t& replayed) {
  const std::string where = fmt::format("worker {} episode {} step {}: step result", logged.worker_id, logged.episode_id,
                                        logged.step_index);
  auto check = [&](const char* field, auto a, auto b) {
    if (!(a == b)) throw ReplayMismatch(fmt::format("{} field {}: logged {}, replayed {}", where, field, a, b));
  };
  check("grasp_succeeded", logged.grasp_succeeded, replayed.grasp_succeeded);
  check("target_item_id", logged.target_item_id, replayed.target_item_id);
  if (!sameBits(logged.reward, replayed.reward)) check("reward", logged.reward, replayed.reward);
  check("removed_ids", fmt::format("{}", fmt::join(logged.removed_ids, ",")), fmt::format("{}", fmt::join(replayed.removed_ids, ",")));
  check("fell_out_ids", fmt::format("{}", fmt::join(logged.fell_out_ids, ",")), fmt::format("{}", fmt::join(replayed.fell_out_ids, ",")));
  check("episode_done", logged.episode_done, replayed.episode_done);
  check("termination", static_cast<int>(logged.termination), static_cast<int>(replayed.termination));
}

namespace {

/// What a replay re-executed and compared (for its closing line).
struct ReplayCounts {
  std::int64_t episodes = 0, steps = 0, states_compared = 0, incomplete = 0;
  int workers = 0;  // that had episodes to replay
};

/// The catalog of `worker_id`'s logged sim_info (or the override), loaded once per folder and
/// checked against the log's hash.
const deepbin::Catalog& catalogOf(int worker_id, const deepbin::sim_info_t& info,
                                  const std::optional<std::string>& catalog_override, const deepbin::RunConfig& run_config,
                                  std::map<std::string, deepbin::Catalog>& catalogs) {
  const std::string catalog_dir = catalog_override ? *catalog_override : info.catalog_dir;
  auto found = catalogs.find(catalog_dir);
  if (found == catalogs.end()) {
    deepbin::Catalog catalog = deepbin::loadRunCatalog(catalog_dir, run_config);  // as deepbin_sim does
    found = catalogs.emplace(catalog_dir, std::move(catalog)).first;
  }
  const deepbin::Catalog& catalog = found->second;
  if (catalog.hash() != static_cast<std::uint64_t>(info.catalog_hash)) {
    throw std::runtime_error(fmt::format("worker {}: catalog '{}' has hash {:016x}, the log's is {:016x} (pass the "
                                         "run's --catalog)", worker_id, catalog_dir.empty() ? "(built-in)" : catalog_dir,
                                         catalog.hash(), static_cast<std::uint64_t>(info.catalog_hash)));
  }
  return catalog;
}

/// The first logged action of `key` that the simulator accepts (the one it executed then).
deepbin::StepResult executeLoggedAction(deepbin::PileSim& sim, const LoggedWorker& logged, int worker_id, StepKey key,
                                        const tx::ValidationLimits& limits) {
  if (const auto a = logged.actions.find(key); a != logged.actions.end()) {
    for (const auto& msg : a->second) {
      try {
        return sim.step(tx::fromMessage(msg, limits));
      } catch (const std::exception&) {
        continue;  // rejected by the simulator then, too
      }
    }
  }
  throw ReplayMismatch(fmt::format("worker {} episode {} step {}: the log has a step result but no action the "
                                   "simulator accepts", worker_id, key.first, key.second));
}

/// Re-executes one logged episode step by step, comparing each state and result.
void replayEpisode(deepbin::PileSim& sim, const LoggedWorker& logged, int worker_id, std::int64_t episode,
                   const deepbin::Catalog& catalog, const tx::ValidationLimits& limits, ReplayCounts& counts) {
  sim.reset(static_cast<std::uint64_t>(logged.info->pile_seed), episode);
  ++counts.episodes;
  for (int step = 0;; ++step) {
    const StepKey key{episode, step};
    if (const auto s = logged.states.find(key); s != logged.states.end()) {
      comparePileStates(s->second, tx::toMessage(sim.state(), worker_id, catalog.hash(), 0));
      ++counts.states_compared;
    }
    const auto r = logged.results.find(key);
    if (r == logged.results.end()) {
      ++counts.incomplete;  // the log ends inside this episode (or the result was lost)
      return;
    }
    const deepbin::StepResult result = executeLoggedAction(sim, logged, worker_id, key, limits);
    ++counts.steps;
    compareResults(r->second, tx::toMessage(result, tx::MessageHeader{0, worker_id, episode, step}, 0.0));
    if (result.done) return;
  }
}

/// Re-executes the logged episodes of one worker (those with id `only_episode`, when given).
void replayWorker(const std::string& path, int worker_id, const LoggedWorker& logged,
                  const std::optional<std::string>& catalog_override, const deepbin::RunConfig& run_config,
                  std::optional<std::int64_t> only_episode, std::map<std::string, deepbin::Catalog>& catalogs,
                  ReplayCounts& counts) {
  if (!logged.info) {
    if (logged.states.empty()) return;  // only actions for a worker that never ran
    throw std::runtime_error(fmt::format("log '{}' has pile states of worker {} but no {} message (recorded by a "
                                         "deepbin_sim without replay support?)", path, worker_id, kSimInfoChannel));
  }
  const deepbin::Catalog& catalog = catalogOf(worker_id, *logged.info, catalog_override, run_config, catalogs);
  deepbin::SimConfig config = run_config.sim;
  config.items_per_episode = logged.info->items_per_episode;
  deepbin::PileSim sim(catalog, config, run_config.gripper);
  const tx::ValidationLimits limits = tx::limitsFor(static_cast<int>(catalog.items.size()), config.crate);
  std::set<std::int64_t> episode_ids;
  for (const auto& [key, state] : logged.states) {
    if (!only_episode || key.first == *only_episode) episode_ids.insert(key.first);
  }
  if (!episode_ids.empty()) ++counts.workers;
  for (const std::int64_t episode : episode_ids) replayEpisode(sim, logged, worker_id, episode, catalog, limits, counts);
}

}  // namespace

int replayLog(const std::string& path, const std::optional<std::string>& catalog_override,
              const deepbin::RunConfig& run_config, std::optional<std::int64_t> only_episode) {
  const LoggedRun run = readLog(path);
  std::map<std::string, deepbin::Catalog> catalogs;  // by folder
  ReplayCounts counts;
  try {
    for (const auto& [worker_id, logged] : run.workers) {
      replayWorker(path, worker_id, logged, catalog_override, run_config, only_episode, catalogs, counts);
    }
  } catch (const ReplayMismatch& e) {
    spdlog::error("replay MISMATCH (first difference): {}", e.what());
    return 1;
  }
  if (run.truncated) {
    spdlog::error("{}; everything before it matched ({} pile states compared)", run.truncation, counts.states_compared);
    return 1;
  }
  if (counts.workers == 0) {
    if (only_episode) {
      spdlog::error("log '{}' ({} events) has no pile state of episode {}", path, run.events, *only_episode);
    } else {
      spdlog::error("log '{}' ({} events) holds no pile states to replay", path, run.events);
    }
    return 1;
  }
  spdlog::info("replay OK: {} worker(s), {} episodes{} ({} ending with the log), {} steps re-executed, {} pile states "
               "identical bit for bit, {} events in the log ({} undecodable)",
               counts.workers, counts.episodes,
               only_episode ? fmt::format(" with id {}", *only_episode) : "", counts.incomplete, counts.steps,
               counts.states_compared, run.events, run.undecodable);
  return 0;
}

}  // namespace deepbin::replay
