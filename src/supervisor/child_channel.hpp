// The child side of the launcher's handshake: a process started by the supervisor finds the
// write ends of two pipes in its environment (DEEPBIN_READY_FD, DEEPBIN_PROGRESS_FD) and says
// through them when it really serves and how far it got. Started any other way, both are no-ops.
#pragma once

#include <string>

namespace deepbin::supervisor {

/// Environment variable naming the fd a child writes its one "ready" line to.
inline constexpr const char* kReadyFdEnvVar = "DEEPBIN_READY_FD";
/// Environment variable naming the fd a child writes progress lines (one JSON object each) to.
inline constexpr const char* kProgressFdEnvVar = "DEEPBIN_PROGRESS_FD";
/// The fd numbers the supervisor gives the pipes in a child.
inline constexpr int kChildReadyFd = 3;
inline constexpr int kChildProgressFd = 4;

/// Call once the process serves (its subscriptions are made): writes "ready\n" to the fd of
/// DEEPBIN_READY_FD and closes it. Later calls, and calls without the variable, do nothing.
/// Throws std::runtime_error when the variable is set but not a usable fd.
void announceReady();

/// Writes `json_line` (one JSON object, no newline) and a newline to the fd of
/// DEEPBIN_PROGRESS_FD; nothing without the variable. Never blocks the caller for long: a
/// full pipe (a launcher that does not read) drops the line.
void reportProgress(const std::string& json_line);

}  // namespace deepbin::supervisor
