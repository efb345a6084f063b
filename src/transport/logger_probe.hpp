// Readiness of an LCM logger: it counts as recording only once a probe message published on
// its URL is in its log file. So a run started after the check has every message in its log.
#pragma once

#include <functional>
#include <string>

namespace deepbin::transport {

/// The channel of the probe messages (a few per run, at the start of its log; readers of a
/// run's log skip channels they do not know).
inline constexpr const char* kLoggerProbeChannel = "DEEPBIN_LOGGER_PROBE";

/// Publishes a probe (a unique text) on `lcm_url` every 50 ms until the LCM log `log_path`
/// (read with lcm's event log API) holds it. `still_alive` is called every round and may throw
/// (the logger died, a stop signal). Throws std::runtime_error naming the URL and the file
/// when the probe is not recorded within `timeout_s`, or when LCM cannot be opened.
void waitUntilLoggerRecords(const std::string& lcm_url, const std::string& log_path, double timeout_s,
                            const std::function<void()>& still_alive);

/// Probe messages in the log file (0 when it does not exist yet).
int countLoggedProbes(const std::string& log_path, const std::string& payload);

}  // namespace deepbin::transport
