// What the process benchmarks (bench scale, soak, flood) read of each child after it ended:
// the exit stats it wrote beside its log (supervisor/exit_stats.hpp: sim.log -> sim.stats.json),
// never its log lines. Fractions are rounded to 3 decimals, as the JSON has always printed them.
#pragma once

#include "supervisor/exit_stats.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace deepbin::launcher {

/// The exit stats of the child whose log is `log_file`; nothing when it wrote none (killed, or
/// started without DEEPBIN_STATS_FILE); throws LaunchError naming the file when it is malformed.
std::optional<supervisor::ExitStats> exitStatsOfLog(const std::string& log_file);

/// busy_s / wall_s of that child (3 decimals), nothing without stats or busy time.
std::optional<double> busyFractionOfLog(const std::string& log_file);
/// cpu_s / wall_s of that child (3 decimals), nothing without stats.
std::optional<double> cpuFractionOfLog(const std::string& log_file);
/// counts[name] of that child (0 when it counted none), nothing without stats.
std::optional<std::int64_t> countOfLog(const std::string& log_file, const std::string& name);
/// seconds[name] of that child (0 when absent), nothing without stats.
std::optional<double> secondsOfLog(const std::string& log_file, const std::string& name);

/// `value` rounded to `decimals` decimals.
double rounded(double value, int decimals);

}  // namespace deepbin::launcher
