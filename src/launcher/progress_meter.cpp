// The launcher's progress bar / progress lines (see progress_meter.hpp).
#include "launcher/progress_meter.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace deepbin::launcher {

std::string clockText(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  if (s >= 3600) return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{}:{:02}", s / 60, s % 60);
}

namespace {

/// Done and wanted in the run's own unit, and the unit's name.
struct Amount {
  double done, wanted;
  const char* unit;
};

Amount amountOf(const AgentProgress& p) {
  if (p.steps_wanted > 0) return {static_cast<double>(p.steps_done), static_cast<double>(p.steps_wanted), "steps"};
  return {static_cast<double>(p.episodes_done), static_cast<double>(p.episodes_wanted), "episodes"};
}

}  // namespace

ProgressMeter::ProgressMeter(std::string label, bool terminal, double line_every_s)
    : label_(std::move(label)), terminal_(terminal), line_every_s_(line_every_s),
      last_line_at_(std::chrono::steady_clock::now()) {}

std::string ProgressMeter::describe(const AgentProgress& p) {
  const Amount a = amountOf(p);
  const double rate = p.elapsed_s > 0 ? a.done / p.elapsed_s : 0.0;
  const double left_s = rate > 0 ? (a.wanted - a.done) / rate : NAN;
  const double percent = a.wanted > 0 ? 100.0 * a.done / a.wanted : 0.0;
  return fmt::format("{:.0f}/{:.0f} {} ({:.0f}%), {:.2f} {}/s, return {:.3f}, {} left", a.done, a.wanted, a.unit,
                     percent, rate, a.unit, p.running_return, clockText(left_s));
}

void ProgressMeter::update(const AgentProgress& progress) {
  const Amount a = amountOf(progress);
  show(a.wanted > 0 ? a.done / a.wanted : 0.0, describe(progress));
}

void ProgressMeter::show(double fraction, const std::string& text) {
  last_text_ = text;
  if (terminal_) {
    constexpr int kWidth = 24;
    const int filled = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * kWidth);
    std::fprintf(stderr, "\r[deepbin] %s [%s%s] %s\033[K", label_.c_str(), std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), text.c_str());
    std::fflush(stderr);
    drawn_ = true;
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_line_at_).count() >= line_every_s_) {
    last_line_at_ = now;
    std::fprintf(stderr, "[deepbin] %s: %s\n", label_.c_str(), text.c_str());
  }
}

void ProgressMeter::finish() {
  if (terminal_ && drawn_) {
    std::fprintf(stderr, "\n");
    drawn_ = false;
  } else if (!terminal_ && last_text_) {
    std::fprintf(stderr, "[deepbin] %s: %s\n", label_.c_str(), last_text_->c_str());
  }
}

}  // namespace deepbin::launcher
