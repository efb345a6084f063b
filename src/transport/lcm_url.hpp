// Chooses the LCM URL a process uses (--lcm-url, else LCM_DEFAULT_URL, else LCM's default)
// and refuses URLs whose traffic could leave this host (udpm with ttl != 0, remote tcpq).
#pragma once

#include <stdexcept>
#include <string>

namespace deepbin::transport {

/// LCM's own default: multicast that stays on this host (ttl=0).
inline constexpr const char* kLcmDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";
/// The environment variable LCM itself reads.
inline constexpr const char* kLcmUrlEnvVar = "LCM_DEFAULT_URL";

class LcmUrlError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct ResolvedLcmUrl {
  std::string url;
  std::string source;  // "--lcm-url", "LCM_DEFAULT_URL" or "default"
};

/// Socket receive buffer a udpm URL gets when it names none [bytes]. The kernel's default
/// (~208 KiB, a few hundred small datagrams) overflows under a junk flood while a process
/// is busy stepping or learning, and real messages are then lost; the kernel caps the value
/// at net.core.rmem_max.
inline constexpr int kDefaultUdpmReceiveBufferBytes = 4 * 1024 * 1024;

/// `url` with `recv_buf_size=bytes` added when it is udpm/mpudpm and has no recv_buf_size
/// option; any other URL unchanged.
std::string withDefaultReceiveBuffer(const std::string& url, int bytes = kDefaultUdpmReceiveBufferBytes);

/// Picks `cli_url` when non-empty, else `env_url` when non-null and non-empty, else
/// kLcmDefaultUrl, checks it with checkUrlStaysOnHost and adds the default receive buffer
/// (withDefaultReceiveBuffer).
ResolvedLcmUrl resolveLcmUrl(const std::string& cli_url, const char* env_url,
                             bool allow_off_host = false);
/// Same, reading LCM_DEFAULT_URL from the environment.
ResolvedLcmUrl resolveLcmUrl(const std::string& cli_url, bool allow_off_host = false);

/// Time-to-live of a udpm/mpudpm URL: the `ttl` option, or 0 (LCM's default) when absent.
/// Throws LcmUrlError when the URL is not udpm/mpudpm or the ttl is not an integer.
int udpmTtl(const std::string& url);

/// Throws LcmUrlError (naming the URL and the reason) unless the URL keeps traffic on this
/// host: udpm/mpudpm with ttl=0, memq, file, or tcpq to localhost/127.x. With
/// `allow_off_host` only the syntax is checked.
void checkUrlStaysOnHost(const std::string& url, bool allow_off_host = false);

}  // namespace deepbin::transport
