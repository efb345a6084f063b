// The launcher's own SIGINT/SIGTERM: caught (not fatal), remembered, and read by the
// supervisor's wait loops, which then stop every child's process group.
#pragma once

namespace deepbin::supervisor {

/// Installs handlers for SIGINT and SIGTERM that record the signal (and ignores SIGPIPE).
void installStopSignalHandlers();
/// The first stop signal received (SIGINT or SIGTERM), 0 when none yet.
int stopSignalReceived();
/// Records `signal` as if it had arrived (tests; a launcher stopping on its own error).
void requestStop(int signal);
/// Forgets a recorded stop signal (tests only).
void clearStopRequestForTesting();

}  // namespace deepbin::supervisor
