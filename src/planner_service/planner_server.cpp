// The planner process's protocol without any transport (implementation): the state checks,
// the per-worker reply cache and the planning-time statistics.
#include "planner_service/planner_server.hpp"
#include "supervisor/exit_stats.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <ctime>
#include <exception>
#include <utility>

namespace deepbin::planner_service {

namespace tx = deepbin::transport;

PlannerServer::PlannerServer(CandidatePlanner& planner, SearchMode mode, int worker_filter, int catalog_size,
                             std::uint64_t catalog_hash, CandidatesSender send, TimeSource now)
    : planner_(planner), mode_(mode), worker_filter_(worker_filter), catalog_hash_(catalog_hash),
      send_(std::move(send)), now_(std::move(now)), started_(now_()) {
  limits_ = tx::limitsFor(catalog_size, planner.checker().crate());
}

StateVerdict PlannerServer::reject(StateOutcome outcome, const std::string& kind, const std::string& text) {
  log_.warn(kind, text);
  return {outcome, text};
}

StateVerdict PlannerServer::onPileState(const void* data, std::size_t size) {
  const auto handler_started = now_();
  StateVerdict verdict;
  const tx::Decoded<deepbin::pile_state_t> decoded = tx::decodeMessage<deepbin::pile_state_t>(data, size, limits_);
  if (!decoded) {
    verdict = reject(StateOutcome::Malformed, "malformed pile state rejected", decoded.error);
  } else if (const deepbin::pile_state_t& msg = *decoded.message; worker_filter_ >= 0 && msg.worker_id != worker_filter_) {
    log_.note("pile state of another worker ignored");
    verdict = {StateOutcome::ForeignWorker, fmt::format("worker {}, this planner serves worker {}", msg.worker_id,
                                                        worker_filter_)};
  } else if (static_cast<std::uint64_t>(msg.catalog_hash) != catalog_hash_) {
    verdict = reject(StateOutcome::OtherCatalog, "pile state for another catalog rejected",
                     fmt::format("worker {} episode {} step {}: catalog_hash {:016x}, ours {:016x}", msg.worker_id,
                                 msg.episode_id, msg.step_index, static_cast<std::uint64_t>(msg.catalog_hash),
                                 catalog_hash_));
  } else {
    try {
      verdict = answer(msg);
    } catch (const std::exception& e) {
      verdict = reject(StateOutcome::Invalid, "pile state rejected",
                       fmt::format("worker {} episode {} step {}: {}", msg.worker_id, msg.episode_id, msg.step_index,
                                   e.what()));
    }
  }
  busy_s_ += std::chrono::duration<double>(now_() - handler_started).count();  // also for rejections
  return verdict;
}

StateVerdict PlannerServer::answer(const deepbin::pile_state_t& msg) {
  const PileState state = tx::fromMessage(msg, limits_);
  const std::uint64_t seed = CandidatePlanner::stateSeed(state, 0);
  auto cached = last_reply_.find(msg.worker_id);
  if (cached != last_reply_.end() && cached->second.episode_id == msg.episode_id &&
      cached->second.step_index == msg.step_index && cached->second.state_seed == seed) {
    ++answered_from_cache_;
    cached->second.reply.utime = tx::nowUtime();
    send_(cached->second.reply);
    return {StateOutcome::ReplyResent, ""};
  }
  const auto started = now_();
  const std::vector<Candidate> candidates = planner_.plan(state, mode_);
  recordPlanTime(std::chrono::duration<double, std::milli>(now_() - started).count());
  ++planned_;
  std::vector<tx::PlannedGrasp> planned;
  planned.reserve(candidates.size());
  for (const Candidate& c : candidates) {
    if (planned.size() == static_cast<std::size_t>(tx::kMaxCandidates)) break;
    planned.push_back(tx::PlannedGrasp{c.action, c.grasp_index});
  }
  const tx::MessageHeader header{tx::nowUtime(), msg.worker_id, msg.episode_id, msg.step_index};
  LastReply reply{msg.episode_id, msg.step_index, seed, tx::toMessage(planned, header)};
  send_(reply.reply);
  remember(msg.worker_id, std::move(reply));
  return {StateOutcome::Planned, ""};
}

void PlannerServer::recordPlanTime(double plan_ms) {
  // (The last kPlanTimesKept only: a planner serving for days must not grow with every state.)
  if (plan_ms_.size() < kPlanTimesKept) {
    plan_ms_.push_back(plan_ms);
  } else {
    plan_ms_[static_cast<std::size_t>(planned_) % kPlanTimesKept] = plan_ms;
  }
}

void PlannerServer::remember(int worker_id, LastReply reply) {
  if (last_reply_.size() >= kRepliesKept && last_reply_.find(worker_id) == last_reply_.end()) {
    // (junk worker ids must not grow the cache without bound: forget the lowest id's reply)
    last_reply_.erase(last_reply_.begin());
  }
  last_reply_[worker_id] = std::move(reply);
}

void PlannerServer::logSummary() const {
  const double wall_s = std::chrono::duration<double>(now_() - started_).count();
  std::vector<double> sorted = plan_ms_;
  std::sort(sorted.begin(), sorted.end());
  const double median_ms = sorted.empty() ? 0.0 : sorted[sorted.size() / 2];
  spdlog::info("stopping (signal): {} states planned (median {:.3f} ms of the last ones), {} re-sent states answered from cache",
               planned_, median_ms, answered_from_cache_);
  for (const auto& [kind, n] : log_.counts()) spdlog::info("{} x {}", n, kind);
  spdlog::info("busy: busy_s={:.3f} wall_s={:.3f} busy_fraction={:.3f} cpu_s={:.3f} states={}", busy_s_, wall_s,
               wall_s > 0 ? busy_s_ / wall_s : 0.0, static_cast<double>(std::clock()) / CLOCKS_PER_SEC,
               planned_ + answered_from_cache_);
  supervisor::ExitStats stats{"deepbin_planner", wall_s, busy_s_, supervisor::processCpuSeconds(), {},
                              {{"states_planned", static_cast<std::int64_t>(planned_)},
                               {"answered_from_cache", static_cast<std::int64_t>(answered_from_cache_)}}};
  for (const auto& [kind, n] : log_.counts()) stats.counts[kind] = static_cast<std::int64_t>(n);
  supervisor::writeExitStats(stats);  // (DEEPBIN_STATS_FILE: the launcher's benchmarks read it)
}

}  // namespace deepbin::planner_service
