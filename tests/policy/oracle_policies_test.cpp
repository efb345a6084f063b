// Tests of the lowest/highest oracle policies on a scripted pile state.
#include "policy/oracle_policies.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace deepbin {
namespace {

PileState scriptedPile() {
  PileState s;
  const std::pair<int, double> id_z[] = {{7, 0.030}, {2, 0.012}, {9, 0.081}, {4, 0.012}, {5, 0.081}, {1, 0.050}};
  for (const auto& [id, z] : id_z) {
    ItemPose p;
    p.item_id = id;
    p.position_m = {0.001 * id, -0.002 * id, z};
    s.items.push_back(p);
  }
  return s;
}

TEST(OraclePolicies, LowestTakesSmallestZTieBrokenBySmallerId) {
  const GraspAction a = chooseOracleAction(OraclePolicy::Lowest, scriptedPile());
  EXPECT_EQ(a.kind, GraspAction::Kind::OracleRemove);
  EXPECT_EQ(a.item_id, 2);  // z 0.012 shared by ids 2 and 4
  EXPECT_DOUBLE_EQ(a.depth_m, 0.012);
}

TEST(OraclePolicies, HighestTakesLargestZTieBrokenBySmallerId) {
  const GraspAction a = chooseOracleAction(OraclePolicy::Highest, scriptedPile());
  EXPECT_EQ(a.kind, GraspAction::Kind::OracleRemove);
  EXPECT_EQ(a.item_id, 5);  // z 0.081 shared by ids 9 and 5
  EXPECT_DOUBLE_EQ(a.x_m, 0.005);
}

TEST(OraclePolicies, OrderOfItemsDoesNotMatter) {
  PileState s = scriptedPile();
  std::reverse(s.items.begin(), s.items.end());
  EXPECT_EQ(chooseOracleAction(OraclePolicy::Lowest, s).item_id, 2);
  EXPECT_EQ(chooseOracleAction(OraclePolicy::Highest, s).item_id, 5);
}

TEST(OraclePolicies, EmptyPileAndParsing) {
  EXPECT_EQ(chooseOracleAction(OraclePolicy::Lowest, PileState{}).kind, GraspAction::Kind::NoCandidate);
  EXPECT_EQ(parseOraclePolicy("lowest"), OraclePolicy::Lowest);
  EXPECT_EQ(parseOraclePolicy("highest"), OraclePolicy::Highest);
  EXPECT_STREQ(toString(OraclePolicy::Highest), "highest");
  EXPECT_THROW(parseOraclePolicy("random"), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
