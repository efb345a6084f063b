// Progress of a long job on stderr: a bar redrawn in place on a terminal, else a line about
// every 10 s. An agent's run: episodes or steps done of wanted, rate, running return and time
// left; any other job (fuzz): a fraction done and its own text.
#pragma once

#include "launcher/results.hpp"

#include <chrono>
#include <optional>
#include <string>

namespace deepbin::launcher {

class ProgressMeter {
 public:
  /// `label` e.g. "eval greedy"; `terminal`: draw a bar (else lines every `line_every_s`).
  ProgressMeter(std::string label, bool terminal, double line_every_s = 10.0);
  /// A new progress report; draws (terminal) or prints a line when due.
  void update(const AgentProgress& progress);
  /// Any job's progress: `fraction` (0..1) done, described by `text`.
  void show(double fraction, const std::string& text);
  /// Ends the bar's line (terminal) or prints the last line.
  void finish();
  /// The text of one report: "12/20 episodes (60%), 1.3 episodes/s, return 2.41, 0:06 left".
  static std::string describe(const AgentProgress& progress);

 private:
  std::string label_;
  bool terminal_;
  double line_every_s_;
  std::optional<std::string> last_text_;
  std::chrono::steady_clock::time_point last_line_at_;
  bool drawn_ = false;
};

/// A duration as "m:ss" or "h:mm:ss" ("?" when unknown or negative).
std::string clockText(double seconds);

}  // namespace deepbin::launcher
