// `deepbin bench scale`, `bench soak` and `bench flood` (further down), printing one JSON object each.
// scale: end-to-end throughput with 1, 2, 4 workers. For each count N:
// N deepbin_planner + N deepbin_sim + one deepbin_agent (dqn, learning on) on a private URL for
// T seconds; prints one JSON object (attempts per second, each process's busy and CPU fraction
// from the exit stats it writes (supervisor/exit_stats.hpp), the simulators' split between steps
// and resets, load).
#include "launcher/commands.hpp"

#include "launcher/bench_stats.hpp"
#include "launcher/effective_config.hpp"
#include "launcher/lcm_choice.hpp"
#include "launcher/run_processes.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

namespace deepbin::launcher {
namespace {

namespace fs = std::filesystem;
namespace sv = deepbin::supervisor;
using Json = nlohmann::ordered_json;  // (keys in the order written, as the script printed them)

/// The first three fields of /proc/loadavg.
std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

/// The folder of a bench's logs: `keep` (created when missing), else a new one in /tmp that
/// finishBench removes.
fs::path benchFolder(const std::string& keep, const std::string& bench) {
  if (!keep.empty()) {
    fs::create_directories(keep);
    return keep;
  }
  std::string pattern = "/tmp/deepbin_bench_" + bench + ".XXXXXX";
  if (::mkdtemp(pattern.data()) == nullptr) throw LaunchError("bench " + bench + ": cannot make a folder in /tmp");
  return pattern;
}

/// Ends a bench's JSON with the load before and after and where the logs are, removes a
/// temporary log folder and prints the JSON.
void finishBench(Json& json, const std::string& load_before, const std::string& keep, const fs::path& base) {
  json["loadavg_before"] = load_before;
  json["loadavg_after"] = loadAverage();
  json["logs"] = keep.empty() ? "(removed)" : base.string();
  if (keep.empty()) fs::remove_all(base);
  std::cout << json.dump() << std::endl;
}

/// `value` as JSON, null when there is none.
template <typename T>
Json orNull(const std::optional<T>& value) {
  return value ? Json(*value) : Json(nullptr);
}

Json readJsonFile(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw LaunchError("cannot read " + path.string());
  Json j = Json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw LaunchError(path.string() + " is not a JSON object");
  return j;
}

Json field(const Json& j, const char* key) { return j.contains(key) ? j.at(key) : Json(nullptr); }

}  // namespace

int runBenchScale(const LaunchContext& context, const BenchScaleOptions& o) {
  if (!std::regex_match(o.seconds, std::regex("[1-9][0-9]*"))) {
    throw LaunchError("bench scale: --seconds '" + o.seconds + "' is not a positive integer");
  }
  std::vector<int> counts;
  {
    std::istringstream words(o.workers);
    for (std::string word; words >> word;) {
      if (!std::regex_match(word, std::regex("[1-9][0-9]*"))) {
        throw LaunchError("bench scale: worker count '" + word + "' is not a positive integer");
      }
      counts.push_back(std::stoi(word));
    }
  }
  if (counts.empty()) throw LaunchError("bench scale: --workers '" + o.workers + "' names no worker count");
  checkEffectiveConfig("", o.sets);  // (before a folder is made)
  const fs::path base = benchFolder(o.keep, "scale");
  const std::string config = writeEffectiveConfig(base / "config.toml", "", o.sets);  // (--set), every child's
  const std::string load_before = loadAverage();
  Json json = Json::object();
  std::optional<double> rate_1, rate_2;
  for (const int n : counts) {
    const fs::path out = base / fmt::format("workers_{}", n);
    fs::remove_all(out);
    fs::create_directories(out);
    const std::string url = privateLcmUrl();
    {
      RunProcesses run(context, url);
      run.startWorkers(n, true, "", config, out, {"--lcm-url", url, "--seed", "11", "--config", config});
      std::vector<std::string> agent_args{"--lcm-url", url, "--policy", "dqn", "--train", "--features", "simple",
                                          "--model", "mlp", "--steps", "100000000", "--checkpoint-every", "100000000",
                                          "--seed", "11", "--max-wall-s", o.seconds, "--out", (out / "agent").string(),
                                          "--config", config};
      if (n > 1) agent_args.insert(agent_args.end(), {"--workers", std::to_string(n)});
      const sv::ExitStatus status = run.runAgent(agent_args, (out / "agent.log").string(), false, "");
      if (!status.success()) {
        std::cerr << run.logTail(*run.agent());
        throw LaunchError(fmt::format("bench scale: deepbin_agent exited with {} ({})", status.describe(), out.string()));
      }
      run.supervisor().stopAll();  // (the simulators and planners write their exit stats on the way out)
    }
    const Json summary = readJsonFile(out / "agent" / "train_summary.json");
    const Json rate = field(summary, "attempts_per_s_total");
    json[fmt::format("attempts_per_s_{}", n)] = rate;
    if (rate.is_number() && n == 1) rate_1 = rate.get<double>();
    if (rate.is_number() && n == 2) rate_2 = rate.get<double>();
    Json busy = Json::object(), cpu = Json::object();
    busy["agent"] = field(summary, "agent_busy_fraction");
    cpu["agent"] = orNull(cpuFractionOfLog((out / "agent.log").string()));
    double step_s = 0.0, reset_s = 0.0;
    for (int w = 0; w < n; ++w) {
      const std::string sim_log = workerLog("sim", w, out), planner_log = workerLog("planner", w, out);
      busy[fmt::format("sim_{}", w)] = orNull(busyFractionOfLog(sim_log));
      busy[fmt::format("planner_{}", w)] = orNull(busyFractionOfLog(planner_log));
      cpu[fmt::format("sim_{}", w)] = orNull(cpuFractionOfLog(sim_log));
      cpu[fmt::format("planner_{}", w)] = orNull(cpuFractionOfLog(planner_log));
      step_s += secondsOfLog(sim_log, "step").value_or(0.0);
      reset_s += secondsOfLog(sim_log, "reset").value_or(0.0);
    }
    step_s = rounded(step_s, 3);
    reset_s = rounded(reset_s, 3);
    json[fmt::format("busy_fraction_{}", n)] = busy;
    json[fmt::format("cpu_fraction_{}", n)] = cpu;
    json[fmt::format("sim_step_s_{}", n)] = step_s;
    json[fmt::format("sim_reset_s_{}", n)] = reset_s;
    json[fmt::format("steps_total_{}", n)] = field(summary, "steps_total");
    json[fmt::format("largest_batch_{}", n)] = field(summary, "largest_batch");
    log(fmt::format("bench scale: {} worker(s): {} attempts/s", n, rate.dump()));
  }
  json["speedup_2_over_1"] = (rate_1 && rate_2 && *rate_1 > 0) ? Json(rounded(*rate_2 / *rate_1, 3)) : Json(nullptr);
  json["seconds_per_run"] = std::stoi(o.seconds);
  json["cores"] = availableCores();
  finishBench(json, load_before, o.keep, base);
  return 0;
}

}  // namespace deepbin::launcher

// `deepbin bench soak`: planner + sim + DQN training agent for M minutes with a small replay
// buffer (so it is full early), the RSS of each process sampled every S seconds; prints one
// JSON object: steps, RSS at the start, when the replay filled and at the end, memory growth
// per hour after it filled (least-squares slope), bad messages each process rejected, worker
// restarts, re-sends, checkpoint write times, load.
namespace deepbin::launcher {
namespace {

/// VmRSS of process `pid` [kB], nothing when it is gone.
std::optional<double> rssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtod(line.c_str() + 6, nullptr);
  }
  return std::nullopt;
}

double nowEpochS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The time of an spdlog line "[2026-12-12 09:29:14.281] ..." (local time) [s since the epoch].
std::optional<double> logLineTime(const std::string& line) {
  if (line.size() < 25 || line[0] != '[') return std::nullopt;
  std::tm tm{};
  std::istringstream in(line.substr(1, 19));
  in >> std::get_time(&tm, "%Y-%m-%d %H:%M:%S");
  if (in.fail()) return std::nullopt;
  tm.tm_isdst = -1;
  const std::time_t seconds = std::mktime(&tm);
  return static_cast<double>(seconds) + std::strtod(line.substr(20, 4).c_str(), nullptr);
}

struct RssSample {
  double t_s;
  double kb[3];  // planner, sim, agent
};

}  // namespace

namespace {

/// Runs the soak's planner, simulator and training agent for o.minutes, sampling their RSS
/// every o.sample_s seconds into the returned list and base/rss.txt.
std::vector<RssSample> runSoakProcesses(const LaunchContext& context, const BenchSoakOptions& o, const fs::path& base) {
  const std::string url = privateLcmUrl();
  const double sample_s = std::stod(o.sample_s);
  std::vector<RssSample> samples;
  const std::string config = writeEffectiveConfig(base / "config.toml", "", o.sets);  // (--set), every child's
  RunProcesses run(context, url);
  const sv::Supervisor::Id planner = run.startPlanner("", config, (base / "planner.log").string(), -1);
  run.startWorkers(1, false, "", config, base, {"--lcm-url", url, "--seed", "11", "--config", config});
  const sv::Supervisor::Id sim = run.sims().front();
  const sv::Supervisor::Id agent =
      run.startAgent({"--lcm-url", url, "--policy", "dqn", "--train", "--features", "simple", "--model", "mlp", "--steps",
                      "1000000000", "--checkpoint-every", o.checkpoint_every, "--replay-capacity", o.replay_capacity,
                      "--seed", "11", "--max-wall-s", std::to_string(std::stoll(o.minutes) * 60),
                      "--first-candidates-timeout-s", "120", "--out", (base / "agent").string(), "--config", config},
                     (base / "agent.log").string(), false);
  log(fmt::format("bench soak: {} min (logs: {}), RSS every {} s", o.minutes, base.string(), o.sample_s));
  std::ofstream rss(base / "rss.txt");
  rss << "t_s planner_kb sim_kb agent_kb\n";
  double next_sample = 0.0;
  const pid_t pids[3] = {run.supervisor().pid(planner), run.supervisor().pid(sim), run.supervisor().pid(agent)};
  const sv::ExitStatus status = run.waitAgent("", [&] {
    const double now = nowEpochS();
    if (now < next_sample) return;
    next_sample = now + sample_s;
    RssSample s{now, {0, 0, 0}};
    bool complete = true;
    for (int k = 0; k < 3; ++k) {
      const std::optional<double> kb = rssKb(pids[k]);
      complete = complete && kb.has_value();
      s.kb[k] = kb.value_or(0.0);
    }
    if (!complete) return;
    samples.push_back(s);
    rss << fmt::format("{:.6f} {:.0f} {:.0f} {:.0f}\n", s.t_s, s.kb[0], s.kb[1], s.kb[2]) << std::flush;
  });
  if (!status.success()) {
    std::cerr << run.logTail(agent);
    throw LaunchError(fmt::format("bench soak: deepbin_agent exited with {} ({})", status.describe(), base.string()));
  }
  run.supervisor().stopAll();
  return samples;
}

/// When (log time) and at how many steps the agent's replay buffer filled, from its log line.
struct ReplayFull {
  std::optional<double> at_s;
  Json steps = nullptr;
};

ReplayFull replayFullFromLog(const fs::path& agent_log) {
  static const std::regex full(R"(replay buffer full: [0-9]+ transitions at ([0-9]+) steps)");
  std::ifstream in(agent_log);
  std::smatch m;
  for (std::string line; std::getline(in, line);) {
    if (std::regex_search(line, m, full)) return {logLineTime(line), Json(std::stoll(m[1]))};
  }
  return {};
}

/// One process's RSS figures: over all samples (t, kB) and over those after the replay filled,
/// with the least-squares growth after it.
Json rssFigures(const std::vector<std::pair<double, double>>& all, const std::vector<std::pair<double, double>>& after) {
  const auto max_of = [](const std::vector<std::pair<double, double>>& v) {
    double m = v.front().second;
    for (const auto& p : v) m = std::max(m, p.second);
    return m;
  };
  const auto min_of = [](const std::vector<std::pair<double, double>>& v) {
    double m = v.front().second;
    for (const auto& p : v) m = std::min(m, p.second);
    return m;
  };
  Json entry = Json::object();
  entry["start_kb"] = all.empty() ? Json(nullptr) : Json(all.front().second);
  entry["end_kb"] = all.empty() ? Json(nullptr) : Json(all.back().second);
  entry["max_kb"] = all.empty() ? Json(nullptr) : Json(max_of(all));
  entry["at_replay_full_kb"] = after.empty() ? Json(nullptr) : Json(after.front().second);
  entry["after_full_min_kb"] = after.empty() ? Json(nullptr) : Json(min_of(after));
  entry["after_full_max_kb"] = after.empty() ? Json(nullptr) : Json(max_of(after));
  entry["growth_kb_per_hour"] = nullptr;
  entry["growth_percent_per_hour"] = nullptr;
  if (after.size() >= 3 && after.back().first - after.front().first > 0) {
    double mt = 0, mr = 0;
    for (const auto& [t, r] : after) {
      mt += t;
      mr += r;
    }
    mt /= static_cast<double>(after.size());
    mr /= static_cast<double>(after.size());
    double num = 0, den = 0;
    for (const auto& [t, r] : after) {
      num += (t - mt) * (r - mr);
      den += (t - mt) * (t - mt);
    }
    const double slope = num / den;  // kB/s
    entry["growth_kb_per_hour"] = rounded(slope * 3600, 1);
    entry["growth_percent_per_hour"] = rounded(100 * slope * 3600 / after.front().second, 3);
  }
  return entry;
}

Json rssOfProcesses(const std::vector<RssSample>& samples, const std::optional<double>& full_at) {
  Json processes = Json::object();
  const char* names[3] = {"planner", "sim", "agent"};
  for (int k = 0; k < 3; ++k) {
    std::vector<std::pair<double, double>> all, after;
    for (const RssSample& s : samples) {
      all.emplace_back(s.t_s, s.kb[k]);
      if (full_at && s.t_s >= *full_at) after.emplace_back(s.t_s, s.kb[k]);
    }
    processes[names[k]] = rssFigures(all, after);
  }
  return processes;
}

/// The training summary's checkpoint writes, restarts and re-sends into `out`.
void addTrainingFigures(const Json& summary, Json& out) {
  std::vector<double> writes;
  if (summary.contains("checkpoint_write_s") && summary.at("checkpoint_write_s").is_array()) {
    for (const Json& w : summary.at("checkpoint_write_s")) writes.push_back(w.get<double>());
  }
  double write_sum = 0, write_max = 0;
  for (double w : writes) {
    write_sum += w;
    write_max = std::max(write_max, w);
  }
  std::int64_t restarts = 0, resends = 0;
  if (summary.contains("workers") && summary.at("workers").is_array()) {
    for (const Json& w : summary.at("workers")) {
      restarts += w.value("restarts", std::int64_t{0});
      resends += w.value("resends", std::int64_t{0});
    }
  }
  out["restarts"] = restarts;
  out["resends"] = resends;
  out["checkpoint_writes"] = writes.size();
  out["checkpoint_write_s_mean"] = writes.empty() ? Json(nullptr) : Json(rounded(write_sum / writes.size(), 4));
  out["checkpoint_write_s_max"] = writes.empty() ? Json(nullptr) : Json(rounded(write_max, 4));
}

}  // namespace

int runBenchSoak(const LaunchContext& context, const BenchSoakOptions& o) {
  for (const std::string& v : {o.minutes, o.replay_capacity, o.checkpoint_every, o.sample_s}) {
    if (!std::regex_match(v, std::regex("[1-9][0-9]*"))) throw LaunchError("bench soak: '" + v + "' is not a positive integer");
  }
  checkEffectiveConfig("", o.sets);  // (before a folder is made)
  const fs::path base = benchFolder(o.keep, "soak");
  const std::string load_before = loadAverage();
  const std::vector<RssSample> samples = runSoakProcesses(context, o, base);
  const Json summary = readJsonFile(base / "agent" / "train_summary.json");
  const ReplayFull full = replayFullFromLog(base / "agent.log");
  const double t0 = samples.empty() ? 0.0 : samples.front().t_s;
  const Json wall = field(summary, "wall_s"), steps = field(summary, "steps_total");
  Json out = Json::object();
  out["minutes"] = std::stoll(o.minutes);
  out["steps"] = steps;
  out["steps_per_s"] = (wall.is_number() && steps.is_number() && wall.get<double>() > 0)
                           ? Json(rounded(steps.get<double>() / wall.get<double>(), 2)) : Json(nullptr);
  out["replay_capacity"] = std::stoll(o.replay_capacity);
  out["note"] = "small replay buffer (--replay-capacity) so it fills early; growth is the RSS slope after it filled";
  out["replay_full_after_s"] = (full.at_s && !samples.empty()) ? Json(rounded(*full.at_s - t0, 1)) : Json(nullptr);
  out["replay_full_at_steps"] = full.steps;
  out["growth_window_s"] = (full.at_s && !samples.empty()) ? Json(rounded(samples.back().t_s - *full.at_s, 1)) : Json(nullptr);
  out["rss"] = rssOfProcesses(samples, full.at_s);
  out["samples"] = samples.size();
  out["bad_messages"] = {{"agent", field(summary, "malformed_messages")},
                         {"sim", orNull(countOfLog((base / "sim.log").string(), "malformed action rejected"))},
                         {"planner", orNull(countOfLog((base / "planner.log").string(), "malformed pile state rejected"))}};
  Json training = Json::object();
  addTrainingFigures(summary, training);
  for (const auto& [key, value] : training.items()) out[key] = value;
  out["episodes"] = field(summary, "episodes");
  out["terminations"] = field(summary, "terminations");
  finishBench(out, load_before, o.keep, base);
  return 0;
}

}  // namespace deepbin::launcher

// `deepbin bench flood`: the same run clean and under a flood of junk on all four deepbin
// channels at F times the clean run's per-channel message rate: an oracle evaluation (sim +
// agent, N episodes) and a DQN training with the planner (T seconds); prints one JSON object
// (steps/s, slowdowns, junk sent, rejected counts, re-sends, kernel receive-buffer drops, load).
namespace deepbin::launcher {
namespace {

/// Raw LCM datagrams of junk ("LC02", a sequence number, the channel, 0..400 random bytes) on
/// the multicast group of a udpm URL (ttl 0), `rate` per second on each channel, from a thread.
class JunkPublisher {
 public:
  JunkPublisher(const std::string& url, double rate, std::vector<std::string> channels)
      : rate_(rate), channels_(std::move(channels)) {
    static const std::regex udpm(R"(udpm://([0-9.]+):([0-9]+).*)");
    std::smatch m;
    if (!std::regex_match(url, m, udpm)) throw LaunchError("bench flood: '" + url + "' is not a udpm URL");
    address_.sin_family = AF_INET;
    address_.sin_port = htons(static_cast<std::uint16_t>(std::stoi(m[2])));
    if (::inet_pton(AF_INET, m[1].str().c_str(), &address_.sin_addr) != 1) throw LaunchError("bench flood: bad address in " + url);
    socket_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, IPPROTO_UDP);
    if (socket_ < 0) throw LaunchError("bench flood: no UDP socket");
    const unsigned char ttl = 0;  // (stays on this host)
    ::setsockopt(socket_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    thread_ = std::thread([this] { publish(); });
  }
  ~JunkPublisher() { stop(); }
  /// Stops the thread; the datagrams sent.
  std::int64_t stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (socket_ >= 0) ::close(socket_);
    socket_ = -1;
    return sent_;
  }

 private:
  void publish() {
    std::mt19937 rng(0x5EED);
    std::uniform_int_distribution<int> length(0, 400), byte(0, 255);
    std::uint32_t seq = 0;
    auto next_at = std::chrono::steady_clock::now();
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / rate_));
    std::string datagram;
    while (!stop_) {
      for (const std::string& channel : channels_) {
        datagram.assign({'L', 'C', '0', '2'});
        for (int shift = 24; shift >= 0; shift -= 8) datagram += static_cast<char>((seq >> shift) & 0xff);
        datagram += channel;
        datagram += '\0';
        const int n = length(rng);
        for (int i = 0; i < n; ++i) datagram += static_cast<char>(byte(rng));
        ::sendto(socket_, datagram.data(), datagram.size(), 0, reinterpret_cast<const sockaddr*>(&address_), sizeof address_);
        ++seq;
        ++sent_;
      }
      next_at += period;
      const auto now = std::chrono::steady_clock::now();
      if (next_at > now) {
        std::this_thread::sleep_until(next_at);
      } else if (now - next_at > std::chrono::seconds(2)) {
        next_at = now;  // far behind (loaded machine): do not burst for ever
      }
    }
  }

  double rate_;
  std::vector<std::string> channels_;
  sockaddr_in address_{};
  int socket_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> sent_{0};
  std::thread thread_;
};

/// UDP datagrams the kernel dropped for a full socket receive buffer (whole host).
std::int64_t udpReceiveBufferErrors() {
  std::ifstream in("/proc/net/snmp");
  int seen = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Udp:", 0) != 0 || ++seen != 2) continue;
    std::istringstream fields(line);
    std::string field_text;
    for (int i = 0; i < 6 && fields >> field_text; ++i) {
    }
    return std::stoll(field_text);
  }
  return 0;
}

/// The re-sends of every worker in an agent's summary (null when it has no "workers").
Json workerResends(const Json& summary) {
  if (!summary.contains("workers") || !summary.at("workers").is_array()) return nullptr;
  std::int64_t total = 0;
  for (const Json& w : summary.at("workers")) total += w.value("resends", std::int64_t{0});
  return total;
}

}  // namespace

int runBenchFlood(const LaunchContext& context, const BenchFloodOptions& o) {
  if (!std::regex_match(o.factor, std::regex("[0-9]+([.][0-9]+)?"))) throw LaunchError("bench flood: --factor '" + o.factor + "' is not a number");
  if (!std::regex_match(o.episodes, std::regex("[1-9][0-9]*"))) {
    throw LaunchError("bench flood: --episodes '" + o.episodes + "' is not a positive integer");
  }
  if (!std::regex_match(o.seconds, std::regex("[1-9][0-9]*"))) throw LaunchError("bench flood: --seconds '" + o.seconds + "' is not a positive integer");
  checkEffectiveConfig("", o.sets);  // (before a folder is made)
  const fs::path base = benchFolder(o.keep, "flood");
  const std::string config = writeEffectiveConfig(base / "config.toml", "", o.sets);  // (--set), every child's
  const std::string load_before = loadAverage();
  const std::vector<std::string> channels{"DEEPBIN_PILE_STATE", "DEEPBIN_CANDIDATES", "DEEPBIN_ACTION", "DEEPBIN_STEP_RESULT"};
  const double factor = std::stod(o.factor);
  Json json = Json::object();
  for (const std::string kind : {"eval", "train"}) {
    std::optional<double> clean_rate;
    for (const std::string mode : {"clean", "flooded"}) {
      const fs::path out = base / (kind + "_" + mode);
      fs::remove_all(out);
      fs::create_directories(out);
      const std::string url = privateLcmUrl();
      std::unique_ptr<JunkPublisher> flood;
      double rate = 0;
      std::int64_t sent = 0;
      Json summary;
      double took_s = 0;
      std::int64_t drops0 = 0;
      {
        RunProcesses run(context, url);
        if (kind == "train") run.startPlanner("", config, (out / "planner.log").string(), -1);
        run.startWorkers(1, false, "", config, out, {"--lcm-url", url, "--seed", "11", "--items", "4", "--config", config});
        if (mode == "flooded") {
          rate = std::max(100.0, std::round(clean_rate.value_or(0.0) * factor));
          flood = std::make_unique<JunkPublisher>(url, rate, channels);
        }
        drops0 = udpReceiveBufferErrors();
        std::vector<std::string> args{"--lcm-url", url, "--seed", "11", "--out", (out / "agent").string(),
                                      "--first-state-timeout-s", "60", "--config", config};
        if (kind == "eval") {
          args.insert(args.end(), {"--policy", "highest", "--episodes", o.episodes});
        } else {
          args.insert(args.end(), {"--policy", "dqn", "--train", "--features", "simple", "--model", "mlp", "--steps",
                                   "100000000", "--checkpoint-every", "500", "--max-wall-s", o.seconds,
                                   "--first-candidates-timeout-s", "120"});
        }
        const auto t0 = std::chrono::steady_clock::now();
        const sv::ExitStatus status = run.runAgent(args, (out / "agent.log").string(), false, "");
        took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (flood) sent = flood->stop();
        if (!status.success()) {
          std::cerr << run.logTail(*run.agent());
          throw LaunchError(fmt::format("bench flood: deepbin_agent ({}, {}) exited with {} ({})", kind, mode,
                                        status.describe(), out.string()));
        }
        run.supervisor().stopAll();
      }
      summary = readJsonFile(out / "agent" / (kind == "train" ? "train_summary.json" : "summary.json"));
      const Json steps = field(summary, "steps_total"), wall = field(summary, "wall_s");  // first state to the end
      Json steps_per_s = nullptr;
      if (steps.is_number() && wall.is_number() && wall.get<double>() > 0) {
        steps_per_s = rounded(steps.get<double>() / wall.get<double>(), 2);
      }
      if (mode == "clean" && steps_per_s.is_number()) clean_rate = steps_per_s.get<double>();
      const std::string key = kind + "_" + mode;
      json[key + "_steps"] = steps;
      json[key + "_wall_s"] = wall;
      json[key + "_steps_per_s"] = steps_per_s;
      json[key + "_malformed_seen_by_agent"] = field(summary, "malformed_messages");
      json[key + "_agent_resends"] = workerResends(summary);
      json[key + "_sim_state_republishes"] = orNull(countOfLog((out / "sim.log").string(), "state_republishes"));
      json[key + "_kernel_rcvbuf_drops_host"] = udpReceiveBufferErrors() - drops0;
      if (mode == "flooded") {
        json[kind + "_junk_per_s_per_channel_target"] = rate;
        json[kind + "_junk_per_s_per_channel_sent"] =
            took_s > 0 ? rounded(static_cast<double>(sent) / static_cast<double>(channels.size()) / took_s, 1) : 0.0;
        json[kind + "_slowdown"] = (clean_rate && steps_per_s.is_number() && steps_per_s.get<double>() > 0)
                                       ? Json(rounded(*clean_rate / steps_per_s.get<double>(), 3)) : Json(nullptr);
      }
      log(fmt::format("bench flood: {} {}: {} steps/s", kind, mode, steps_per_s.dump()));
    }
  }
  json["factor"] = Json::parse(o.factor);  // (as given: 10, not 10.0)
  json["channels_flooded"] = "DEEPBIN_PILE_STATE DEEPBIN_CANDIDATES DEEPBIN_ACTION DEEPBIN_STEP_RESULT";
  json["cores"] = availableCores();
  finishBench(json, load_before, o.keep, base);
  return 0;
}

}  // namespace deepbin::launcher
