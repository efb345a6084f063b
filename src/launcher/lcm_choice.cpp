// Private LCM URLs on free ports (see lcm_choice.hpp).
#include "launcher/lcm_choice.hpp"

#include "launcher/launch_context.hpp"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <random>

namespace deepbin::launcher {
namespace {

/// True when a UDP socket can bind `port` (no SO_REUSEADDR: a bus's receiving socket on
/// that port makes the bind fail).
bool udpPortFree(int port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool free = ::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
  ::close(fd);
  return free;
}

}  // namespace

std::string privateLcmUrl() {
  std::random_device random;
  std::uniform_int_distribution<int> port_of(20000, 59999);
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int port = port_of(random);
    if (udpPortFree(port)) return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
  }
  throw LaunchError("no free UDP port found for a private LCM URL");
}

std::string chooseLcmUrl(const std::string& given, UrlFallback fallback) {
  if (!given.empty()) return given;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && *env != '\0') return env;
  return fallback == UrlFallback::Private ? privateLcmUrl() : "udpm://239.255.76.67:7667?ttl=0";
}

}  // namespace deepbin::launcher
