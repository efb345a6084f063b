// Starting and waiting for a run's children in order (see run_processes.hpp).
#include "launcher/run_processes.hpp"

#include "launcher/graspdb_cache.hpp"
#include "launcher/progress_meter.hpp"
#include "launcher/results.hpp"
#include "supervisor/child_channel.hpp"
#include "supervisor/exit_stats.hpp"
#include "supervisor/stop_signals.hpp"
#include "files/tool_paths.hpp"
#include "transport/logger_probe.hpp"

#include <fmt/format.h>
#include <unistd.h>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;
namespace sv = deepbin::supervisor;

constexpr double kPlannerReadyTimeoutS = 600.0;  // it may build the grasp database first
constexpr double kSimReadyTimeoutS = 120.0;
constexpr double kLoggerProbeTimeoutS = 20.0;

}  // namespace

std::string workerLog(const std::string& kind, int worker, const fs::path& dir) {
  return (dir / (worker == 0 ? kind + ".log" : fmt::format("{}_{}.log", kind, worker))).string();
}

RunProcesses::RunProcesses(const LaunchContext& context, std::string url)
    : context_(context), url_(std::move(url)), supervisor_(context.supervisorOptions()) {}

void RunProcesses::startLogger(const std::string& log_file, const fs::path& out) {
  sv::ChildSpec spec;
  spec.name = "lcm-logger";
  // (Debian's lcm-logger 1.3.1 lists -l but accepts only the long form --lcm-url=.)
  spec.argv = {resolveDebianTool("lcm-logger", "liblcm-bin"), "-q", "-f", "--lcm-url=" + url_, log_file};
  spec.log_path = (out / "lcm-logger.log").string();
  logger_ = supervisor_.start(spec);
  transport::waitUntilLoggerRecords(url_, log_file, kLoggerProbeTimeoutS, [this] {
    if (const int signal = sv::stopSignalReceived()) throw sv::StopRequested(signal);
    supervisor_.checkServices();
  });
}

sv::Supervisor::Id RunProcesses::startPlanner(const std::string& catalog, const std::string& config,
                                              const std::string& log_file, int worker) {
  const std::string cache = graspdbCachePath(context_, catalog, config);
  fs::create_directories(fs::path(cache).parent_path());
  sv::ChildSpec spec;
  spec.name = worker < 0 ? "deepbin_planner" : fmt::format("deepbin_planner (worker {})", worker);
  spec.argv = {context_.app("deepbin_planner"), "--lcm-url", url_, "--graspdb-cache", cache};
  if (!catalog.empty()) spec.argv.insert(spec.argv.end(), {"--catalog", catalog});
  if (!config.empty()) spec.argv.insert(spec.argv.end(), {"--config", config});
  if (worker >= 0) spec.argv.insert(spec.argv.end(), {"--worker-id", std::to_string(worker)});
  spec.log_path = log_file;
  spec.stats_path = sv::statsPathForLog(log_file);
  spec.ready_pipe = true;
  const sv::Supervisor::Id id = supervisor_.start(spec);
  supervisor_.waitReady(id, kPlannerReadyTimeoutS);
  planners_.push_back(id);
  return id;
}

void RunProcesses::startWorkers(int n, bool with_planner, const std::string& catalog, const std::string& config,
                                const fs::path& out, const std::vector<std::string>& sim_args) {
  if (with_planner) {
    for (int w = 0; w < n; ++w) startPlanner(catalog, config, workerLog("planner", w, out), n == 1 ? -1 : w);
  }
  std::vector<sv::Supervisor::Id> sims;
  for (int w = 0; w < n; ++w) {
    sv::ChildSpec spec;
    spec.name = fmt::format("deepbin_sim (worker {})", w);
    spec.argv = {context_.app("deepbin_sim")};
    spec.argv.insert(spec.argv.end(), sim_args.begin(), sim_args.end());
    spec.argv.insert(spec.argv.end(), {"--worker-id", std::to_string(w)});
    spec.log_path = workerLog("sim", w, out);
    spec.stats_path = sv::statsPathForLog(spec.log_path);
    spec.ready_pipe = true;
    sims.push_back(supervisor_.start(spec));
  }
  for (sv::Supervisor::Id id : sims) supervisor_.waitReady(id, kSimReadyTimeoutS);
  sims_.insert(sims_.end(), sims.begin(), sims.end());
}

sv::Supervisor::Id RunProcesses::startAgent(const std::vector<std::string>& args, const std::string& log_file,
                                            bool append_log) {
  sv::ChildSpec spec;
  spec.name = "deepbin_agent";
  spec.argv = {context_.app("deepbin_agent")};
  spec.argv.insert(spec.argv.end(), args.begin(), args.end());
  spec.log_path = log_file;
  spec.stats_path = sv::statsPathForLog(log_file);
  spec.append_log = append_log;
  spec.progress_pipe = true;
  spec.service = false;
  agent_ = supervisor_.start(spec);
  return *agent_;
}

sv::ExitStatus RunProcesses::waitAgent(const std::string& label, const std::function<void()>& tick) {
  ProgressMeter meter(label, ::isatty(STDERR_FILENO) == 1);
  const auto show = [&] {
    for (const std::string& line : supervisor_.takeProgress(*agent_)) {
      sv::reportProgress(line);  // passed on when this launcher reports to one (run's training)
      if (label.empty()) continue;
      if (const std::optional<AgentProgress> p = parseAgentProgress(line)) meter.update(*p);
    }
    if (tick) tick();
  };
  sv::ExitStatus status;
  try {
    status = supervisor_.waitExit(*agent_, show);
  } catch (...) {
    meter.finish();
    throw;
  }
  show();
  meter.finish();
  return status;
}

sv::ExitStatus RunProcesses::runAgent(const std::vector<std::string>& args, const std::string& log_file,
                                      bool append_log, const std::string& label) {
  startAgent(args, log_file, append_log);
  return waitAgent(label);
}

bool RunProcesses::loggerRunning() { return logger_ && !supervisor_.exited(*logger_); }

}  // namespace deepbin::launcher
