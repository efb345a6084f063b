// Probes an LCM logger until its log holds a probe message (see logger_probe.hpp).
#include "transport/logger_probe.hpp"

#include <lcm/lcm-cpp.hpp>
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <thread>

namespace deepbin::transport {

int countLoggedProbes(const std::string& log_path, const std::string& payload) {
  if (!std::filesystem::exists(log_path)) return 0;
  lcm::LogFile log(log_path, "r");
  if (!log.good()) return 0;
  int found = 0;
  // (A partly written last event reads as the end of the log.)
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    if (event->channel == kLoggerProbeChannel && static_cast<std::size_t>(event->datalen) == payload.size() &&
        std::memcmp(event->data, payload.data(), payload.size()) == 0) {
      ++found;
    }
  }
  return found;
}

void waitUntilLoggerRecords(const std::string& lcm_url, const std::string& log_path, double timeout_s,
                            const std::function<void()>& still_alive) {
  lcm::LCM lcm(lcm_url);
  if (!lcm.good()) throw std::runtime_error(fmt::format("logger probe: cannot open LCM at '{}'", lcm_url));
  std::random_device random;
  const std::string payload = fmt::format("deepbin logger probe pid {} token {:08x}{:08x}", ::getpid(), random(), random());
  const auto started = std::chrono::steady_clock::now();
  for (;;) {
    if (still_alive) still_alive();
    lcm.publish(kLoggerProbeChannel, payload.data(), static_cast<unsigned>(payload.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (countLoggedProbes(log_path, payload) > 0) return;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() > timeout_s) {
      throw std::runtime_error(fmt::format("lcm-logger did not record a probe message on '{}' within {:.0f} s "
                                           "(log file '{}')", lcm_url, timeout_s, log_path));
    }
  }
}

}  // namespace deepbin::transport
