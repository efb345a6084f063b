// The benchmarks' reading of the children's exit stats (see bench_stats.hpp).
#include "launcher/bench_stats.hpp"

#include "launcher/launch_context.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace deepbin::launcher {
namespace {

namespace sv = deepbin::supervisor;

std::optional<double> rounded3(const std::optional<double>& value) {
  return value ? std::optional<double>(rounded(*value, 3)) : std::nullopt;
}

}  // namespace

double rounded(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

std::optional<sv::ExitStats> exitStatsOfLog(const std::string& log_file) {
  const std::string path = sv::statsPathForLog(log_file);
  if (path.empty() || !std::filesystem::exists(path)) return std::nullopt;
  try {
    return sv::readExitStats(path);
  } catch (const std::runtime_error& e) {
    throw LaunchError(e.what());
  }
}

std::optional<double> busyFractionOfLog(const std::string& log_file) {
  const std::optional<sv::ExitStats> stats = exitStatsOfLog(log_file);
  return stats ? rounded3(stats->busyFraction()) : std::nullopt;
}

std::optional<double> cpuFractionOfLog(const std::string& log_file) {
  const std::optional<sv::ExitStats> stats = exitStatsOfLog(log_file);
  return stats ? rounded3(stats->cpuFraction()) : std::nullopt;
}

std::optional<std::int64_t> countOfLog(const std::string& log_file, const std::string& name) {
  const std::optional<sv::ExitStats> stats = exitStatsOfLog(log_file);
  return stats ? std::optional<std::int64_t>(stats->count(name)) : std::nullopt;
}

std::optional<double> secondsOfLog(const std::string& log_file, const std::string& name) {
  const std::optional<sv::ExitStats> stats = exitStatsOfLog(log_file);
  if (!stats) return std::nullopt;
  const auto it = stats->seconds.find(name);
  return it == stats->seconds.end() ? 0.0 : it->second;
}

}  // namespace deepbin::launcher
