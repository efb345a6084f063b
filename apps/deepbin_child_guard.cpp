// deepbin_child_guard PARENT_PID PROGRAM [ARGS...]: what the launcher's supervisor spawns
// instead of PROGRAM. Asks the kernel to SIGKILL this process when its parent dies
// (PR_SET_PDEATHSIG survives exec), exits if the parent is already gone, closes every fd
// above the handshake pipes (3, 4), then becomes PROGRAM. So no child outlives the launcher,
// even when the launcher is killed with SIGKILL.
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: deepbin_child_guard PARENT_PID PROGRAM [ARGS...]\n");
    return 2;
  }
  char* end = nullptr;
  const long parent = std::strtol(argv[1], &end, 10);
  if (end == argv[1] || *end != '\0' || parent <= 1) {
    std::fprintf(stderr, "deepbin_child_guard: PARENT_PID '%s' is not a process id\n", argv[1]);
    return 2;
  }
  if (::prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) {
    std::fprintf(stderr, "deepbin_child_guard: prctl(PR_SET_PDEATHSIG): %s\n", std::strerror(errno));
    return 111;
  }
  if (::getppid() != static_cast<pid_t>(parent)) return 111;  // the launcher died before the prctl
  ::close_range(5, ~0U, 0);
  ::execv(argv[2], argv + 2);
  std::fprintf(stderr, "deepbin_child_guard: cannot execute '%s': %s\n", argv[2], std::strerror(errno));
  return 127;
}
