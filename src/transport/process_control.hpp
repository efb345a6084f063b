// Plumbing every deepbin process shares: a stop flag set by SIGINT/SIGTERM, and a log of
// rejected or unexpected messages that counts every one but prints only a few of each kind.
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace deepbin::transport {

/// Messages LCM may queue for one subscription before it drops new ones. LCM's default (30)
/// fills within ~10 ms under a junk flood while a process is busy (a step, a reset, a
/// learning update, a checkpoint write), and then real messages are lost and only re-sends
/// recover them. Bounded: a stalled process holds at most this many per channel.
inline constexpr int kSubscriptionQueueCapacity = 20000;

/// Installs SIGINT and SIGTERM handlers that set the flag stopRequested() reads.
void installStopSignalHandlers();
/// True once SIGINT or SIGTERM has arrived (async-signal-safe flag).
bool stopRequested();

/// Counts events by kind; logs the 1st..10th, then every power of two, of each kind.
class RateLimitedLog {
 public:
  void warn(const std::string& kind, const std::string& text);
  /// Counts without logging (expected events, e.g. actions for other workers on a shared URL).
  void note(const std::string& kind) { ++counts_[kind]; }
  std::uint64_t count(const std::string& kind) const {
    const auto it = counts_.find(kind);
    return it == counts_.end() ? 0 : it->second;
  }
  const std::map<std::string, std::uint64_t>& counts() const { return counts_; }

 private:
  std::map<std::string, std::uint64_t> counts_;
};

}  // namespace deepbin::transport
