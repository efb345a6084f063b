// Tests of the significance tests of episode_stats.hpp: Welch's unequal-variance t-test on a
// textbook example (and from summary figures), the paired t-test on the same samples as pairs.
#include "evaluation/episode_stats.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <stdexcept>
#include <vector>

namespace deepbin {
namespace {

// Welch's t-test on the first example of the Wikipedia article "Welch's t-test"
// (t = -2.46, dof = 24.99, two-sided p = 0.021); the values below were computed from the
// samples by hand (exact t and dof; p by Simpson integration of the t density).
TEST(WelchTTest, MatchesTextbookExample) {
  const std::vector<double> a = {27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4};
  const std::vector<double> b = {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4};
  const WelchTTest r = welchTTest(a, b);
  EXPECT_NEAR(r.t, -2.455356398286006, 1e-9);
  EXPECT_NEAR(r.dof, 24.98852929023142, 1e-9);
  EXPECT_NEAR(r.p_less, 0.010689000731439302, 1e-7);
  EXPECT_NEAR(r.p_two_sided, 0.021378001462878604, 1e-7);
  EXPECT_NEAR(r.p_greater, 1.0 - 0.010689000731439302, 1e-7);
  // From summary figures, and symmetric when swapped.
  const WelchTTest s = welchTTest(22.986666666666668, 1.952605097470215, 15, 20.82, 2.804893682731767, 15);
  EXPECT_NEAR(s.t, 2.455356398286006, 1e-9);
  EXPECT_NEAR(s.p_greater, r.p_less, 1e-12);
  // Equal variances and sizes: dof = 2n - 2.
  EXPECT_NEAR(welchTTest(1.0, 2.0, 10, 0.0, 2.0, 10).dof, 18.0, 1e-12);
  EXPECT_THROW(welchTTest(0.0, 1.0, 1, 0.0, 1.0, 5), std::invalid_argument);
  EXPECT_THROW(welchTTest(0.0, 0.0, 5, 1.0, 0.0, 5), std::invalid_argument);
  EXPECT_THROW(welchTTest(std::vector<double>{1.0}, b), std::invalid_argument);
}

// The paired t-test on the same samples taken as pairs: mean difference -2.1667, sd 3.1245,
// t = -2.6857 with 14 dof; p by Simpson integration of the t density (computed by hand).
TEST(PairedTTest, MatchesHandComputedExample) {
  const std::vector<double> a = {27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4};
  const std::vector<double> b = {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4};
  const PairedTTest r = pairedTTest(a, b);
  EXPECT_EQ(r.n, 15);
  EXPECT_NEAR(r.mean_difference, -2.1666666666666665, 1e-12);
  EXPECT_NEAR(r.sd_difference, 3.124480909268123, 1e-12);
  EXPECT_NEAR(r.t, -2.685714574824638, 1e-9);
  EXPECT_DOUBLE_EQ(r.dof, 14.0);
  EXPECT_NEAR(r.p_less, 0.008873010834741077, 1e-7);
  EXPECT_NEAR(r.p_two_sided, 2 * 0.008873010834741077, 2e-7);
  EXPECT_NEAR(r.p_greater + r.p_less, 1.0, 1e-12);
  // Pairing removes the shared part: a constant shift of both samples by pair changes
  // nothing, although it inflates Welch's variances.
  std::vector<double> a2 = a, b2 = b;
  for (std::size_t i = 0; i < a.size(); ++i) a2[i] += 10.0 * i, b2[i] += 10.0 * i;
  EXPECT_NEAR(pairedTTest(a2, b2).t, r.t, 1e-9);
  EXPECT_GT(welchTTest(a2, b2).p_less, 0.3);
  EXPECT_THROW(pairedTTest(a, std::vector<double>(a.begin(), a.end() - 1)), std::invalid_argument);
  EXPECT_THROW(pairedTTest({1.0, 2.0}, {0.0, 1.0}), std::invalid_argument);  // every difference 1
  EXPECT_THROW(pairedTTest({1.0}, {0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
