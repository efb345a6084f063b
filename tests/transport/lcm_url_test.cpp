// Tests of the LCM URL choice (--lcm-url > LCM_DEFAULT_URL > default) and the on-host check.
#include "transport/lcm_url.hpp"

#include <gtest/gtest.h>

namespace deepbin::transport {
namespace {

TEST(LcmUrl, CommandLineWinsOverEnvironmentAndDefault) {
  const ResolvedLcmUrl r = resolveLcmUrl("udpm://239.255.76.67:7100?ttl=0", "udpm://239.255.76.67:7200?ttl=0");
  EXPECT_EQ(r.url, "udpm://239.255.76.67:7100?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(r.source, "--lcm-url");
}

TEST(LcmUrl, EnvironmentWinsOverDefault) {
  const ResolvedLcmUrl r = resolveLcmUrl("", "memq://");
  EXPECT_EQ(r.url, "memq://");
  EXPECT_EQ(r.source, "LCM_DEFAULT_URL");
}

TEST(LcmUrl, EmptyEnvironmentFallsBackToLcmDefault) {
  EXPECT_EQ(resolveLcmUrl("", nullptr).url, "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(resolveLcmUrl("", "").source, "default");
}

// udpm URLs get a large socket receive buffer unless they name one; other providers are
// left alone (a flood of junk must not overflow the kernel's small default buffer).
TEST(LcmUrl, UdpmGetsADefaultReceiveBufferUnlessItNamesOne) {
  EXPECT_EQ(withDefaultReceiveBuffer("udpm://239.255.76.67:7667", 1000), "udpm://239.255.76.67:7667?recv_buf_size=1000");
  EXPECT_EQ(withDefaultReceiveBuffer("udpm://239.255.76.67:7667?ttl=0", 1000),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=1000");
  EXPECT_EQ(withDefaultReceiveBuffer("udpm://239.255.76.67:7667?recv_buf_size=65536&ttl=0", 1000),
            "udpm://239.255.76.67:7667?recv_buf_size=65536&ttl=0");
  EXPECT_EQ(withDefaultReceiveBuffer("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=65536", 1000),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=65536");
  EXPECT_EQ(withDefaultReceiveBuffer("memq://", 1000), "memq://");
  EXPECT_EQ(withDefaultReceiveBuffer("tcpq://127.0.0.1:7700", 1000), "tcpq://127.0.0.1:7700");
  EXPECT_EQ(resolveLcmUrl("", "memq://").url, "memq://");
}

TEST(LcmUrl, TtlParsing) {
  EXPECT_EQ(udpmTtl("udpm://239.255.76.67:7667"), 0);  // LCM's default is 0
  EXPECT_EQ(udpmTtl("udpm://239.255.76.67:7667?ttl=0"), 0);
  EXPECT_EQ(udpmTtl("udpm://239.255.76.67:7667?recv_buf_size=2097152&ttl=3"), 3);
  EXPECT_THROW(udpmTtl("udpm://239.255.76.67:7667?ttl=abc"), LcmUrlError);
  EXPECT_THROW(udpmTtl("memq://"), LcmUrlError);
}

TEST(LcmUrl, NonZeroTtlRefusedWithReasonUnlessAllowed) {
  try {
    resolveLcmUrl("udpm://239.255.76.67:7667?ttl=1", nullptr);
    FAIL() << "ttl=1 accepted";
  } catch (const LcmUrlError& e) {
    EXPECT_NE(std::string(e.what()).find("ttl=1"), std::string::npos) << e.what();
  }
  // The same from the environment.
  EXPECT_THROW(resolveLcmUrl("", "udpm://239.255.76.67:7667?ttl=2"), LcmUrlError);
  EXPECT_NO_THROW(resolveLcmUrl("udpm://239.255.76.67:7667?ttl=1", nullptr, /*allow_off_host=*/true));
}

TEST(LcmUrl, OnHostProvidersAcceptedOthersRefused) {
  EXPECT_NO_THROW(checkUrlStaysOnHost("memq://"));
  EXPECT_NO_THROW(checkUrlStaysOnHost("file:///tmp/x.lcmlog?mode=w"));
  EXPECT_NO_THROW(checkUrlStaysOnHost("tcpq://127.0.0.1:7700"));
  EXPECT_NO_THROW(checkUrlStaysOnHost("tcpq://localhost:7700"));
  EXPECT_THROW(checkUrlStaysOnHost("tcpq://10.1.2.3:7700"), LcmUrlError);
  EXPECT_THROW(checkUrlStaysOnHost("carrier-pigeon://x"), LcmUrlError);
  EXPECT_THROW(checkUrlStaysOnHost("239.255.76.67:7667"), LcmUrlError);  // no provider
}

}  // namespace
}  // namespace deepbin::transport
