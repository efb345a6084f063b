// What a supervised process reports when it ends, as a small JSON file instead of a log line:
// its serving time, busy time, CPU time and named durations and counts. The launcher names the
// file per child in DEEPBIN_STATS_FILE (ChildSpec::stats_path, by convention beside the log:
// sim.log -> sim.stats.json); the child writes it on its way out (writeExitStats, atomically);
// the benchmarks read it back (readExitStats). Started without the variable, writing is a no-op.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

namespace deepbin::supervisor {

/// Environment variable naming the file a child writes its exit stats to.
inline constexpr const char* kStatsFileEnvVar = "DEEPBIN_STATS_FILE";

struct ExitStats {
  std::string process;           // e.g. "deepbin_sim"
  double wall_s = 0.0;           // time it served (from its start of work to its exit) [s]
  std::optional<double> busy_s;  // time it spent working (handlers, steps) [s], when it measures it
  double cpu_s = 0.0;            // CPU time of the process (processCpuSeconds()) [s]
  std::map<std::string, double> seconds;       // named durations [s], e.g. sim: "step", "reset"
  std::map<std::string, std::int64_t> counts;  // named counts, e.g. "steps", "malformed action rejected"

  /// busy_s / wall_s (nothing without busy_s or wall time).
  std::optional<double> busyFraction() const;
  /// cpu_s / wall_s (nothing without wall time): below busyFraction when it waited for a core.
  std::optional<double> cpuFraction() const;
  /// counts[name], 0 when absent.
  std::int64_t count(const std::string& name) const;
};

/// CPU time this process has used so far [s] (std::clock, as the "busy:" log lines print it).
double processCpuSeconds();

/// The stats file of a child whose log is `log_path`: "x.log" -> "x.stats.json" (else
/// log_path + ".stats.json"; empty for an empty log path: no stats).
std::string statsPathForLog(const std::string& log_path);

/// Writes `stats` to the file named by DEEPBIN_STATS_FILE (temporary file + rename, so a
/// reader never sees half a file); returns false, doing nothing, when the variable is unset.
/// Throws std::runtime_error naming the file when it cannot be written.
bool writeExitStats(const ExitStats& stats);
/// writeExitStats to `path` itself.
void writeExitStatsFile(const std::string& path, const ExitStats& stats);

/// Reads a stats file; throws std::runtime_error naming the file (and field) when it is
/// missing, not JSON or has a field of the wrong type.
ExitStats readExitStats(const std::string& path);

}  // namespace deepbin::supervisor
