// A process's exit stats file: written by the child, read by the launcher (see exit_stats.hpp).
#include "supervisor/exit_stats.hpp"
#include "files/atomic_file.hpp"

#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <stdexcept>

namespace deepbin::supervisor {
namespace {

using Json = nlohmann::json;

/// `j[key]` as a number; throws naming the file and field when absent or of another type.
double numberAt(const Json& j, const char* key, const std::string& path) {
  if (!j.contains(key) || !j.at(key).is_number()) {
    throw std::runtime_error(path + ": field '" + key + "' missing or not a number");
  }
  return j.at(key).get<double>();
}

/// The object `j[key]`, nullptr when absent; throws naming the file and field when not an object.
const Json* objectAt(const Json& j, const char* key, const std::string& path) {
  if (!j.contains(key)) return nullptr;
  if (!j.at(key).is_object()) throw std::runtime_error(path + ": field '" + key + "' is not an object");
  return &j.at(key);
}

}  // namespace

std::optional<double> ExitStats::busyFraction() const {
  if (!busy_s || wall_s <= 0) return std::nullopt;
  return *busy_s / wall_s;
}

std::optional<double> ExitStats::cpuFraction() const {
  if (wall_s <= 0) return std::nullopt;
  return cpu_s / wall_s;
}

std::int64_t ExitStats::count(const std::string& name) const {
  const auto it = counts.find(name);
  return it == counts.end() ? 0 : it->second;
}

double processCpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

std::string statsPathForLog(const std::string& log_path) {
  if (log_path.empty()) return "";
  const std::string suffix = ".log";
  if (log_path.size() > suffix.size() && log_path.compare(log_path.size() - suffix.size(), suffix.size(), suffix) == 0) {
    return log_path.substr(0, log_path.size() - suffix.size()) + ".stats.json";
  }
  return log_path + ".stats.json";
}

void writeExitStatsFile(const std::string& path, const ExitStats& stats) {
  Json j = Json::object();
  j["process"] = stats.process;
  j["wall_s"] = stats.wall_s;
  j["busy_s"] = stats.busy_s ? Json(*stats.busy_s) : Json(nullptr);
  j["cpu_s"] = stats.cpu_s;
  j["seconds"] = stats.seconds;
  j["counts"] = stats.counts;
  writeFileAtomically(path, j.dump(2) + "\n");  // (throws FileError naming the file)
}

bool writeExitStats(const ExitStats& stats) {
  const char* path = std::getenv(kStatsFileEnvVar);
  if (path == nullptr || *path == '\0') return false;
  writeExitStatsFile(path, stats);
  return true;
}

ExitStats readExitStats(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read exit stats file '" + path + "'");
  const Json j = Json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::runtime_error(path + ": not a JSON object");
  ExitStats stats;
  if (j.contains("process") && j.at("process").is_string()) stats.process = j.at("process").get<std::string>();
  stats.wall_s = numberAt(j, "wall_s", path);
  stats.cpu_s = numberAt(j, "cpu_s", path);
  if (j.contains("busy_s") && !j.at("busy_s").is_null()) stats.busy_s = numberAt(j, "busy_s", path);
  if (const Json* seconds = objectAt(j, "seconds", path)) {
    for (const auto& [name, value] : seconds->items()) {
      if (!value.is_number()) throw std::runtime_error(path + ": seconds." + name + " is not a number");
      stats.seconds[name] = value.get<double>();
    }
  }
  if (const Json* counts = objectAt(j, "counts", path)) {
    for (const auto& [name, value] : counts->items()) {
      if (!value.is_number_integer()) throw std::runtime_error(path + ": counts." + name + " is not a whole number");
      stats.counts[name] = value.get<std::int64_t>();
    }
  }
  return stats;
}

}  // namespace deepbin::supervisor
