// Typed reading of the agent's summary files and progress lines (see results.hpp).
#include "launcher/results.hpp"

#include "launcher/launch_context.hpp"

#include <nlohmann/json.hpp>

#include <fstream>

namespace deepbin::launcher {
namespace {

template <typename T>
T field(const nlohmann::json& j, const char* name, const std::string& path) {
  if (!j.contains(name)) throw LaunchError("'" + path + "': no field '" + name + "'");
  try {
    return j.at(name).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw LaunchError("'" + path + "': field '" + name + "' has the wrong type (" + j.at(name).dump() + ")");
  }
}

}  // namespace

RunSummary readRunSummary(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw LaunchError("cannot read '" + path + "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw LaunchError("'" + path + "' is not JSON: " + e.what());
  }
  if (!j.is_object()) throw LaunchError("'" + path + "' is not a JSON object");
  RunSummary s;
  s.policy = field<std::string>(j, "policy", path);
  s.episodes = field<std::int64_t>(j, "episodes", path);
  s.seed = field<std::int64_t>(j, "seed", path);
  s.lcm_url = field<std::string>(j, "lcm_url", path);
  s.wall_s = field<double>(j, "wall_s", path);
  s.steps_total = field<std::int64_t>(j, "steps_total", path);
  // (NaN is written as null: no episode, or a ci95 of one episode)
  if (!j.contains("mean_return")) throw LaunchError("'" + path + "': no field 'mean_return'");
  if (!j.at("mean_return").is_null()) s.mean_return = field<double>(j, "mean_return", path);
  if (j.contains("ci95") && !j.at("ci95").is_null()) s.ci95 = field<double>(j, "ci95", path);
  return s;
}

std::optional<AgentProgress> parseAgentProgress(const std::string& line) {
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return std::nullopt;
  try {
    AgentProgress p;
    p.episodes_done = j.at("episodes_done").get<std::int64_t>();
    p.episodes_wanted = j.at("episodes_wanted").get<std::int64_t>();
    p.steps_done = j.at("steps_done").get<std::int64_t>();
    p.steps_wanted = j.at("steps_wanted").get<std::int64_t>();
    p.running_return = j.at("running_return").get<double>();
    p.elapsed_s = j.at("elapsed_s").get<double>();
    return p;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

}  // namespace deepbin::launcher
