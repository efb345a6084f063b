// SIGINT/SIGTERM of the launcher recorded in an async-signal-safe flag (see stop_signals.hpp).
#include "supervisor/stop_signals.hpp"

#include <csignal>

namespace deepbin::supervisor {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void onStopSignal(int signal) {
  if (g_stop_signal == 0) g_stop_signal = signal;
}

}  // namespace

void installStopSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a blocking wait returns EINTR and sees the flag
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

int stopSignalReceived() { return g_stop_signal; }

void requestStop(int signal) {
  if (g_stop_signal == 0) g_stop_signal = signal;
}

void clearStopRequestForTesting() { g_stop_signal = 0; }

}  // namespace deepbin::supervisor
