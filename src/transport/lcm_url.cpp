// Choice and on-host check of the LCM URL (see lcm_url.hpp).
#include "transport/lcm_url.hpp"

#include <cstdlib>
#include <optional>

#include <fmt/format.h>

namespace deepbin::transport {
namespace {

struct UrlParts {
  std::string provider;  // "udpm", "memq", ...
  std::string address;   // between "://" and "?"
  std::string options;   // after "?" (may be empty)
};

UrlParts splitUrl(const std::string& url) {
  const auto scheme_end = url.find("://");
  if (scheme_end == std::string::npos || scheme_end == 0) {
    throw LcmUrlError(fmt::format("LCM URL '{}': expected PROVIDER://ADDRESS[?OPTIONS]", url));
  }
  UrlParts parts;
  parts.provider = url.substr(0, scheme_end);
  const std::string rest = url.substr(scheme_end + 3);
  const auto query = rest.find('?');
  parts.address = rest.substr(0, query);
  if (query != std::string::npos) parts.options = rest.substr(query + 1);
  return parts;
}

bool isMulticastProvider(const std::string& provider) {
  return provider == "udpm" || provider == "mpudpm";
}

/// The value of option `name` in the options part of a URL, if present.
std::optional<std::string> urlOption(const std::string& options, const std::string& name) {
  std::size_t start = 0;
  while (!options.empty() && start <= options.size()) {
    const auto end = options.find('&', start);
    const std::string option = options.substr(start, end == std::string::npos ? std::string::npos : end - start);
    const auto eq = option.find('=');
    if (option.substr(0, eq) == name) return eq == std::string::npos ? std::string() : option.substr(eq + 1);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return std::nullopt;
}

}  // namespace

std::string withDefaultReceiveBuffer(const std::string& url, int bytes) {
  const UrlParts parts = splitUrl(url);
  if (!isMulticastProvider(parts.provider) || urlOption(parts.options, "recv_buf_size")) return url;
  return url + (url.find('?') == std::string::npos ? "?" : "&") + "recv_buf_size=" + std::to_string(bytes);
}

int udpmTtl(const std::string& url) {
  const UrlParts parts = splitUrl(url);
  if (!isMulticastProvider(parts.provider)) {
    throw LcmUrlError(fmt::format("LCM URL '{}': ttl applies to udpm/mpudpm only", url));
  }
  int ttl = 0;  // LCM's default when the option is absent
  std::size_t start = 0;
  while (start <= parts.options.size() && !parts.options.empty()) {
    const auto end = parts.options.find('&', start);
    const std::string option = parts.options.substr(start, end == std::string::npos ? std::string::npos : end - start);
    const auto eq = option.find('=');
    if (option.substr(0, eq) == "ttl") {
      const std::string value = eq == std::string::npos ? "" : option.substr(eq + 1);
      char* value_end = nullptr;
      const long parsed = std::strtol(value.c_str(), &value_end, 10);
      if (value.empty() || *value_end != '\0' || parsed < 0 || parsed > 255) {
        throw LcmUrlError(fmt::format("LCM URL '{}': ttl value '{}' is not an integer in 0..255", url, value));
      }
      ttl = static_cast<int>(parsed);
    }
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return ttl;
}

void checkUrlStaysOnHost(const std::string& url, bool allow_off_host) {
  const UrlParts parts = splitUrl(url);
  if (isMulticastProvider(parts.provider)) {
    const int ttl = udpmTtl(url);  // also checks the syntax
    if (ttl != 0 && !allow_off_host) {
      throw LcmUrlError(fmt::format(
          "LCM URL '{}': ttl={} would send multicast beyond this host; use ttl=0 "
          "(or pass the explicit allow-off-host flag)", url, ttl));
    }
    return;
  }
  if (parts.provider == "memq" || parts.provider == "file") return;
  if (parts.provider == "tcpq") {
    const std::string host = parts.address.substr(0, parts.address.find(':'));
    const bool local = host.empty() || host == "localhost" || host.rfind("127.", 0) == 0;
    if (!local && !allow_off_host) {
      throw LcmUrlError(fmt::format(
          "LCM URL '{}': tcpq host '{}' is not this host (localhost/127.x)", url, host));
    }
    return;
  }
  if (!allow_off_host) {
    throw LcmUrlError(fmt::format("LCM URL '{}': unknown provider '{}' (expected udpm, mpudpm, memq, file or tcpq)",
                                  url, parts.provider));
  }
}

ResolvedLcmUrl resolveLcmUrl(const std::string& cli_url, const char* env_url, bool allow_off_host) {
  ResolvedLcmUrl resolved;
  if (!cli_url.empty()) {
    resolved = {cli_url, "--lcm-url"};
  } else if (env_url != nullptr && env_url[0] != '\0') {
    resolved = {env_url, kLcmUrlEnvVar};
  } else {
    resolved = {kLcmDefaultUrl, "default"};
  }
  checkUrlStaysOnHost(resolved.url, allow_off_host);
  resolved.url = withDefaultReceiveBuffer(resolved.url);
  return resolved;
}

ResolvedLcmUrl resolveLcmUrl(const std::string& cli_url, bool allow_off_host) {
  return resolveLcmUrl(cli_url, std::getenv(kLcmUrlEnvVar), allow_off_host);
}

}  // namespace deepbin::transport
