// The children of one evaluation, training or benchmark run on one LCM URL, started in the
// order that makes a run's log complete and every child ready when the next needs it:
// lcm-logger (ready once it has recorded a probe), planners one by one (ready once they serve),
// simulators (ready once subscribed), then the agent (a job, its progress shown). Planners,
// simulators and the agent write their exit stats beside their logs (sim.log -> sim.stats.json).
#pragma once

#include "launcher/launch_context.hpp"
#include "supervisor/supervisor.hpp"

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace deepbin::launcher {

/// The log file of worker `worker`'s process `kind` (sim, planner): worker 0 keeps the
/// one-worker names (sim.log), the others get sim_W.log.
std::string workerLog(const std::string& kind, int worker, const std::filesystem::path& dir);

class RunProcesses {
 public:
  RunProcesses(const LaunchContext& context, std::string url);

  supervisor::Supervisor& supervisor() { return supervisor_; }

  /// lcm-logger (Debian's, by path) into `log_file` (its own log in `out`), waited for until it
  /// has recorded a probe.
  void startLogger(const std::string& log_file, const std::filesystem::path& out);
  /// deepbin_planner for `worker` (< 0: every worker), waited for until it serves.
  supervisor::Supervisor::Id startPlanner(const std::string& catalog, const std::string& config,
                                          const std::string& log_file, int worker);
  /// `n` workers: a planner each (when `with_planner`; one planner serves every worker when
  /// n = 1), started and waited for one by one (the first builds the grasp database cache),
  /// then one deepbin_sim --worker-id W each with `sim_args`, all waited for until subscribed.
  void startWorkers(int n, bool with_planner, const std::string& catalog, const std::string& config,
                    const std::filesystem::path& out, const std::vector<std::string>& sim_args);
  /// Starts the agent (a job) with its progress pipe.
  supervisor::Supervisor::Id startAgent(const std::vector<std::string>& args, const std::string& log_file, bool append_log);
  /// Waits for the agent, showing its progress under `label` (none when empty), calling `tick`
  /// (may be empty) about every 50 ms; its exit status.
  supervisor::ExitStatus waitAgent(const std::string& label, const std::function<void()>& tick = {});
  /// startAgent, then waitAgent.
  supervisor::ExitStatus runAgent(const std::vector<std::string>& args, const std::string& log_file, bool append_log,
                                  const std::string& label);

  /// True while lcm-logger is still running.
  bool loggerRunning();
  std::string logTail(supervisor::Supervisor::Id id) { return supervisor_.logTail(id, 20); }
  const std::vector<supervisor::Supervisor::Id>& sims() const { return sims_; }
  const std::vector<supervisor::Supervisor::Id>& planners() const { return planners_; }
  std::optional<supervisor::Supervisor::Id> agent() const { return agent_; }
  const std::string& url() const { return url_; }

 private:
  const LaunchContext& context_;
  std::string url_;
  supervisor::Supervisor supervisor_;
  std::optional<supervisor::Supervisor::Id> logger_, agent_;
  std::vector<supervisor::Supervisor::Id> planners_, sims_;
};

}  // namespace deepbin::launcher
