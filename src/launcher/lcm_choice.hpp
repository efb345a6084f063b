// The LCM URL of a command: --lcm-url, else $LCM_DEFAULT_URL, else a private multicast URL
// on a random free port with ttl=0 (so concurrent runs never see each other's messages) or,
// for the tools that watch a bus (spy), LCM's default.
#pragma once

#include <string>

namespace deepbin::launcher {

/// "udpm://239.255.76.67:PORT?ttl=0" with PORT in [20000, 60000) not bound by any UDP socket
/// of this host when chosen; throws LaunchError after 100 ports in use.
std::string privateLcmUrl();

enum class UrlFallback { Private, LcmDefault };

/// `given` when non-empty, else $LCM_DEFAULT_URL when set, else the fallback.
std::string chooseLcmUrl(const std::string& given, UrlFallback fallback);

}  // namespace deepbin::launcher
