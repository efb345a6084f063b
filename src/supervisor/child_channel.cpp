// The child side of the readiness and progress pipes (see child_channel.hpp).
#include "supervisor/child_channel.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

namespace deepbin::supervisor {
namespace {

/// The fd named by environment variable `name`, -1 when unset; throws when not an open fd.
int fdFromEnv(const char* name) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return -1;
  char* end = nullptr;
  errno = 0;
  const long fd = std::strtol(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0' || fd < 0 || fd > 1 << 20) {
    throw std::runtime_error(std::string(name) + "='" + text + "' is not a file descriptor number");
  }
  if (::fcntl(static_cast<int>(fd), F_GETFD) < 0) {
    throw std::runtime_error(std::string(name) + "=" + text + ": fd not open (" + std::strerror(errno) + ")");
  }
  return static_cast<int>(fd);
}

bool writeAll(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

void announceReady() {
  static bool announced = false;
  if (announced) return;
  const int fd = fdFromEnv(kReadyFdEnvVar);
  announced = true;
  if (fd < 0) return;
  const bool ok = writeAll(fd, "ready\n");
  ::close(fd);
  ::unsetenv(kReadyFdEnvVar);  // (not inherited by anything this process starts)
  if (!ok) throw std::runtime_error(std::string("announceReady: writing to ") + kReadyFdEnvVar + " failed: " + std::strerror(errno));
}

void reportProgress(const std::string& json_line) {
  static int fd = -2;  // -2: not looked up yet
  if (fd == -2) {
    fd = fdFromEnv(kProgressFdEnvVar);
    if (fd >= 0) {
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
      ::fcntl(fd, F_SETFD, FD_CLOEXEC);
      ::unsetenv(kProgressFdEnvVar);
    }
  }
  if (fd < 0) return;
  const std::string line = json_line + "\n";
  // Lines up to PIPE_BUF are written whole or not at all; a full pipe drops this one.
  const ssize_t n = ::write(fd, line.data(), line.size());
  if (n < 0 && errno == EPIPE) {
    ::close(fd);
    fd = -1;
  }
}

}  // namespace deepbin::supervisor
