// Tests of the features (dimensions, slot order, encodings), the Q models (sparse forward vs a
// dense reference, backprop vs finite differences) and the optimizers on a known quadratic.
#include "learner/q_features.hpp"
#include "learner/q_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

namespace deepbin {
namespace {

ItemPose pose(int id, double x, double y, double z, Eigen::Quaterniond q = Eigen::Quaterniond::Identity()) {
  ItemPose p;
  p.item_id = id;
  p.position_m = Eigen::Vector3d(x, y, z);
  p.orientation = q;
  return p;
}

ActionFeatures action(int id, double x, double y, double theta, double depth, double p) {
  ActionFeatures a;
  a.item_id = id;
  a.x_m = x;
  a.y_m = y;
  a.theta_rad = theta;
  a.depth_m = depth;
  a.p_grasp = p;
  return a;
}

PileState randomState(std::mt19937_64& rng, int catalog, int items) {
  std::uniform_real_distribution<double> u(-0.15, 0.15), z(0.02, 0.3);
  std::vector<int> ids(catalog);
  for (int i = 0; i < catalog; ++i) ids[i] = i;
  std::shuffle(ids.begin(), ids.end(), rng);
  PileState s;
  for (int i = 0; i < items; ++i) {
    Eigen::Quaterniond q(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized());
    s.items.push_back(pose(ids[i], u(rng), u(rng), z(rng), q));
  }
  return s;
}

std::vector<ActionFeatures> candidatesFor(std::mt19937_64& rng, const PileState& s) {
  std::uniform_real_distribution<double> u(-0.15, 0.15), p(0.0, 1.0), th(-3.0, 3.0);
  std::vector<ActionFeatures> out;
  for (const ItemPose& item : s.items) out.push_back(action(item.item_id, u(rng), u(rng), th(rng), p(rng) * 0.05, p(rng)));
  return out;
}

TEST(Features, DimensionsFollowCatalogAndSlots) {
  FeatureSpec simple{FeatureKind::Simple, 96, 10};
  EXPECT_EQ(simple.inputDim(), 963);
  FeatureSpec complete{FeatureKind::Complete, 96, 10};
  EXPECT_EQ(complete.inputDim(), 10 * 103 + 6);
  FeatureSpec small{FeatureKind::Simple, 7, 3};
  EXPECT_EQ(small.inputDim(), 24);
  EXPECT_THROW((FeatureSpec{FeatureKind::Simple, 0, 3}).validate(), std::invalid_argument);
}

TEST(Features, SimpleIsZTimesOneHotInHeightOrder) {
  FeatureBuilder builder(FeatureSpec{FeatureKind::Simple, 5, 3});
  PileState s;
  s.items = {pose(3, 0, 0, 0.10), pose(1, 0, 0, 0.25), pose(4, 0, 0, 0.05)};
  const Eigen::VectorXf x = builder.dense(s, action(3, 0.01, 0.02, 0.3, 0.04, 0.7));
  ASSERT_EQ(x.size(), 18);
  Eigen::VectorXf expected = Eigen::VectorXf::Zero(18);
  expected[0 * 5 + 1] = 0.25f;  // highest first
  expected[1 * 5 + 3] = 0.10f;
  expected[2 * 5 + 4] = 0.05f;
  expected[15] = 0.04f;  // depth
  expected[16] = 0.7f;   // p_g
  expected[17] = 0.10f;  // z of the target (item 3)
  EXPECT_TRUE(x.isApprox(expected)) << x.transpose();
  // Two items: the last slot stays zero.
  s.items.pop_back();
  const Eigen::VectorXf y = builder.dense(s, action(1, 0, 0, 0, 0.01, 0.5));
  EXPECT_EQ(y.segment(10, 5).squaredNorm(), 0.0f);
  EXPECT_FLOAT_EQ(y[17], 0.25f);
}

// phi_stack: phi_simple's blocks plus the target's depth below the top item and the items
// above it, near (centres within 5 cm horizontally) and anywhere.
TEST(Features, StackCountsTheItemsAboveTheTarget) {
  FeatureBuilder builder(FeatureSpec{FeatureKind::Stack, 6, 5});
  PileState s;
  s.items = {pose(0, 0.00, 0.00, 0.03),    // bottom
             pose(1, 0.03, 0.00, 0.07),    // on item 0 (3 cm aside)
             pose(2, 0.00, 0.04, 0.11),    // on item 0 too (4 cm aside), highest
             pose(3, 0.08, 0.00, 0.05),    // higher than 0 but 8 cm away
             pose(4, -0.045, 0.00, 0.02)};  // lowest, 4.5 cm from item 0
  const Eigen::VectorXf x = builder.dense(s, action(0, 0, 0, 0, 0.02, 0.6));
  ASSERT_EQ(x.size(), 5 * 6 + 6);
  EXPECT_FLOAT_EQ(x[0 * 6 + 2], 0.11f);  // the state block is phi_simple's
  EXPECT_FLOAT_EQ(x[30], 0.02f);
  EXPECT_FLOAT_EQ(x[31], 0.6f);
  EXPECT_FLOAT_EQ(x[32], 0.03f);
  EXPECT_FLOAT_EQ(x[33], 0.08f);         // 0.11 - 0.03 below the top
  EXPECT_FLOAT_EQ(x[34], 0.2f);          // items 1 and 2 near and above
  EXPECT_FLOAT_EQ(x[35], 0.3f);          // items 1, 2, 3 above
  const TargetInfo top = FeatureBuilder::target(s.items.data(), 5, 2);
  EXPECT_EQ(top.above, 0);
  EXPECT_EQ(top.above_near, 0);
  EXPECT_DOUBLE_EQ(top.below_top_m, 0.0);
  const TargetInfo low = FeatureBuilder::target(s.items.data(), 5, 4);
  EXPECT_EQ(low.above, 4);
  EXPECT_EQ(low.above_near, 1);  // only item 0; items 1 and 2 are 7.5 and 6 cm away
  EXPECT_THROW(FeatureBuilder::target(s.items.data(), 5, 5), std::invalid_argument);
  EXPECT_EQ(parseFeatureKind("stack"), FeatureKind::Stack);
  EXPECT_STREQ(toString(FeatureKind::Stack), "stack");
  EXPECT_THROW(parseFeatureKind("support"), std::invalid_argument);
}

// phi_pile on a constructed pile, against values computed by hand (length unit 2 cm): what the
// target rests on and carries, a tilted grasp's tilt and opening, a push's direction against the
// way to the centre and the items in its corridor; grasp-only entries are 0 for a push and
// push-only ones 0 for a grasp.
/// Five items around a target (item 3) for the pile features' hand-computed values.
PileState supportScene() {
  PileState s;
  s.items = {pose(3, 0.05, 0.00, 0.04),    // the target
             pose(5, 0.06, 0.01, 0.09),    // on it (1.4 cm aside)
             pose(7, 0.02, 0.00, 0.01),    // under it (3 cm aside), in the way of a push to -x
             pose(8, -0.04, 0.00, 0.02),   // lower, 9 cm away, 9 cm ahead of a push to -x
             pose(9, -0.06, 0.03, 0.12)};  // higher, far, 11 cm ahead (beyond the corridor)
  return s;
}

/// The scene's push of the target towards -x (at the crate centre), 5 cm.
ActionFeatures pushOfTarget() {
  ActionFeatures push;
  push.item_id = 3;
  push.push = true;
  push.depth_m = 0.03;
  push.push_dx = -1.0;
  push.push_dy = 0.0;
  push.push_length_m = 0.05;
  return push;
}

TEST(Features, PileDescribesSupportTiltAndPushes) {
  FeatureBuilder builder(FeatureSpec{FeatureKind::Pile, 10, 5, 0.02});
  PileState s = supportScene();
  ActionFeatures push = pushOfTarget();
  const Eigen::VectorXf xp = builder.dense(s, push);
  ASSERT_EQ(xp.size(), 5 * 10 + 15);
  EXPECT_FLOAT_EQ(xp[0 * 10 + 9], 6.0f);  // the state block is phi_simple's: item 9 highest, z 6 units
  const float expected_push[15] = {1, 1.5f, 0, 2, 4, 0.1f, 0.2f, 0.1f, 0, 0, 2.5f, 0, 1, 0.2f, 2.5f};
  for (int k = 0; k < 15; ++k) EXPECT_NEAR(xp[50 + k], expected_push[k], 1e-6) << "push entry " << k;
  EXPECT_EQ(FeatureBuilder::pushAhead(s.items.data(), 5, push), 2);  // items 7 and 8
  // The other way (towards +x, away from the centre): inward -1, and nothing ahead (item 5's
  // centre is 1 cm ahead, but it rests on the target and travels with it).
  push.push_dx = 1.0;
  const Eigen::VectorXf xq = builder.dense(s, push);
  EXPECT_NEAR(xq[50 + 12], -1.0f, 1e-6);
  EXPECT_NEAR(xq[50 + 13], 0.0f, 1e-6);
  // A sideways push (+y) from (0.05, 0): perpendicular to the way in, nothing ahead but item 5.
  push.push_dx = 0.0;
  push.push_dy = 1.0;
  const Eigen::VectorXf xs = builder.dense(s, push);
  EXPECT_NEAR(xs[50 + 12], 0.0f, 1e-6);
  EXPECT_NEAR(xs[50 + 13], 0.0f, 1e-6);

  ActionFeatures grasp;
  grasp.item_id = 3;
  grasp.depth_m = 0.045;
  grasp.p_grasp = 0.7;
  grasp.tilt_rad = M_PI / 6.0;
  grasp.opening_m = 0.04;
  grasp.push_dx = 1.0;  // ignored: not a push
  grasp.push_length_m = 0.05;
  const Eigen::VectorXf xg = builder.dense(s, grasp);
  const float expected_grasp[15] = {0, 2.25f, 0.7f, 2, 4, 0.1f, 0.2f, 0.1f, 0.5f, 2, 2.5f, 0, 0, 0, 0};
  for (int k = 0; k < 15; ++k) EXPECT_NEAR(xg[50 + k], expected_grasp[k], 1e-6) << "grasp entry " << k;
  // targetFor with the action = what build() reads; with the id alone the corridor is not counted.
  EXPECT_EQ(builder.targetFor(s.items.data(), 5, push).below_near, 1);
  EXPECT_EQ(builder.targetFor(s.items.data(), 5, 3).ahead, 0);
  push.push_dx = -1.0;
  push.push_dy = 0.0;
  EXPECT_EQ(builder.targetFor(s.items.data(), 5, push).ahead, 2);
  EXPECT_EQ(parseFeatureKind("pile"), FeatureKind::Pile);
  EXPECT_STREQ(toString(FeatureKind::Pile), "pile");
  // A non-finite push field is refused, naming the item.
  push.push_dy = std::nan("");
  EXPECT_THROW(builder.dense(s, push), std::invalid_argument);
}

// phi_local is phi_pile's action block with no state block: the same 15 entries for every
// candidate, nothing per item slot.
TEST(Features, LocalIsThePileActionBlockAlone) {
  FeatureBuilder pile(FeatureSpec{FeatureKind::Pile, 10, 5, 0.02});
  FeatureBuilder local(FeatureSpec{FeatureKind::Local, 10, 5, 0.02});
  EXPECT_EQ(local.spec().stateDim(), 0);
  EXPECT_EQ(local.spec().actionDim(), 15);
  EXPECT_EQ(local.spec().nonZerosPerItem(), 0);
  PileState s = supportScene();
  const ActionFeatures push = pushOfTarget();
  ActionFeatures grasp;
  grasp.item_id = 5;
  grasp.depth_m = 0.045;
  grasp.p_grasp = 0.7;
  grasp.tilt_rad = 0.3;
  grasp.opening_m = 0.04;
  for (const ActionFeatures& a : {push, grasp}) {
    const Eigen::VectorXf xp = pile.dense(s, a);
    const Eigen::VectorXf xl = local.dense(s, a);
    ASSERT_EQ(xl.size(), 15);
    EXPECT_EQ(xl, xp.tail(15)) << (a.push ? "push" : "grasp");
  }
  // Of the hand-computed push of PileDescribesSupportTiltAndPushes: support and corridor.
  const Eigen::VectorXf x = local.dense(s, push);
  EXPECT_NEAR(x[5], 0.1f, 1e-6);   // one item on the target
  EXPECT_NEAR(x[7], 0.1f, 1e-6);   // one under it
  EXPECT_NEAR(x[13], 0.2f, 1e-6);  // two in the push's corridor
  const FeatureBatch batch = local.build(s, {push, grasp});
  EXPECT_EQ(batch.states(), 1);
  EXPECT_TRUE(batch.state_index.empty());
  EXPECT_EQ(parseFeatureKind("local"), FeatureKind::Local);
  EXPECT_STREQ(toString(FeatureKind::Local), "local");
  // The items are still checked: an id outside the catalog is refused.
  s.items[0].item_id = 10;
  EXPECT_THROW(local.build(s, {grasp}), std::invalid_argument);
}

// toActionFeatures carries what phi_pile reads: a push's kind, direction and length; a grasp's
// approach tilt (from its orientation) and opening.
TEST(Features, ActionFeaturesOfTiltedGraspsAndPushes) {
  GraspAction g;
  g.item_id = 4;
  g.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()));
  g.opening_m = 0.031;
  g.p_grasp = 0.8;
  const ActionFeatures fg = toActionFeatures(g);
  EXPECT_FALSE(fg.push);
  EXPECT_NEAR(fg.tilt_rad, 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(fg.opening_m, 0.031);
  EXPECT_EQ(fg.push_length_m, 0.0);
  GraspAction p;
  p.kind = GraspAction::Kind::Push;
  p.item_id = 2;
  p.push_direction = Eigen::Vector3d(0.0, -1.0, 0.0);
  p.push_length_m = 0.05;
  p.opening_m = 0.0;
  const ActionFeatures fp = toActionFeatures(p);
  EXPECT_TRUE(fp.push);
  EXPECT_EQ(fp.push_dx, 0.0);
  EXPECT_EQ(fp.push_dy, -1.0);
  EXPECT_EQ(fp.push_length_m, 0.05);
  EXPECT_EQ(fp.tilt_rad, 0.0);
}

// The near-count's squared-distance shortcut counts exactly what norm() <= kStackRadiusM
// counts, also for centres at the radius and just either side of it; targetFor() gives the
// fields its kind's action block reads (all for phi_stack, z for phi_simple) and the same throws.
TEST(Features, TargetForEqualsTargetOnWhatTheKindReads) {
  auto nearByNorm = [](const PileState& s, int index) {
    int near = 0;
    const ItemPose& self = s.items[index];
    for (const ItemPose& p : s.items) {
      if (&p != &self && p.position_m.z() > self.position_m.z() &&
          (p.position_m.head<2>() - self.position_m.head<2>()).norm() <= kStackRadiusM) {
        ++near;
      }
    }
    return near;
  };
  std::mt19937_64 rng(5);
  const FeatureBuilder stack(FeatureSpec{FeatureKind::Stack, 40, 10});
  const FeatureBuilder simple(FeatureSpec{FeatureKind::Simple, 40, 10});
  const FeatureBuilder complete(FeatureSpec{FeatureKind::Complete, 40, 10});
  int boundary_pairs = 0;
  for (int trial = 0; trial < 300; ++trial) {
    PileState s = randomState(rng, 40, 10);
    // Put some centres at the radius from item 0, exactly or one ulp-ish aside.
    std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI);
    for (int i = 1; i < 4; ++i) {
      const double a = angle(rng), r = kStackRadiusM * (1.0 + (i - 2) * 1e-15);
      s.items[i].position_m.head<2>() = s.items[0].position_m.head<2>() + r * Eigen::Vector2d(std::cos(a), std::sin(a));
      s.items[i].position_m.z() = s.items[0].position_m.z() + 0.01 * i;
      ++boundary_pairs;
    }
    if (trial % 2) s.items[1].position_m.head<2>() = s.items[0].position_m.head<2>() + Eigen::Vector2d(kStackRadiusM, 0.0);
    for (int k = 0; k < 10; ++k) {
      const int id = s.items[k].item_id;
      const TargetInfo expected = FeatureBuilder::target(s.items.data(), 10, id);
      EXPECT_EQ(expected.above_near, nearByNorm(s, k));
      const TargetInfo got = stack.targetFor(s.items.data(), 10, id);
      EXPECT_EQ(got.z_m, expected.z_m);
      EXPECT_EQ(got.below_top_m, expected.below_top_m);
      EXPECT_EQ(got.above, expected.above);
      EXPECT_EQ(got.above_near, expected.above_near);
      EXPECT_EQ(simple.targetFor(s.items.data(), 10, id).z_m, expected.z_m);
    }
  }
  EXPECT_EQ(boundary_pairs, 900);
  const PileState s = randomState(rng, 40, 3);  // ids < 40: item 40 is not in it
  for (const FeatureBuilder* b : {&stack, &simple, &complete}) {
    EXPECT_THROW(b->targetFor(s.items.data(), 3, 40), std::invalid_argument);
  }
}

// Slot order on many ties (equal z, repeated ids) equals std::stable_sort by (z desc, id asc),
// for the counting path (<= 32 items) and the insertion path (more).
TEST(Features, SlotOrderEqualsStableSortWithTies) {
  std::mt19937_64 rng(31);
  for (const int count : {1, 2, 7, 12, 32, 40}) {
    FeatureBuilder builder(FeatureSpec{FeatureKind::Complete, 4, count});
    for (int trial = 0; trial < 20; ++trial) {
      std::uniform_int_distribution<int> z_level(0, 2), id(0, 3);
      PileState s;
      for (int i = 0; i < count; ++i) s.items.push_back(pose(id(rng), 0.001 * i, 0, 0.1 * (1 + z_level(rng))));
      std::vector<int> expected(count);
      for (int i = 0; i < count; ++i) expected[i] = i;
      std::stable_sort(expected.begin(), expected.end(), [&](int a, int b) {
        const double za = s.items[a].position_m.z(), zb = s.items[b].position_m.z();
        if (za != zb) return za > zb;
        return s.items[a].item_id < s.items[b].item_id;
      });
      FeatureBatch batch;
      batch.clear(builder.spec().stateDim(), builder.spec().actionDim());
      builder.addState(batch, s);
      ASSERT_EQ(batch.state_index.size(), static_cast<std::size_t>(8 * count));
      for (int k = 0; k < count; ++k) {
        // Slot k: one-hot id then x_m (= 0.001 * original index) at offset catalog_size.
        const int x_entry = 8 * k + 1;
        ASSERT_EQ(batch.state_index[x_entry], k * 11 + 4);
        EXPECT_EQ(std::lround(batch.state_value[x_entry] / 0.001f), expected[k]) << "count " << count << " slot " << k;
      }
    }
  }
}

TEST(Features, CompleteEncodesPoseAndDoubledAngle) {
  FeatureBuilder builder(FeatureSpec{FeatureKind::Complete, 4, 2});
  PileState s;
  const Eigen::Quaterniond q(-0.5, 0.5, -0.5, 0.5);  // w < 0: stored as -q
  s.items = {pose(2, 0.01, 0.02, 0.03, q), pose(0, 0.04, 0.05, 0.20)};
  const ActionFeatures a = action(2, 0.1, -0.1, 0.4, 0.03, 0.9);
  const Eigen::VectorXf x = builder.dense(s, a);
  ASSERT_EQ(x.size(), 2 * 11 + 6);
  // slot 0: item 0 (z 0.20)
  EXPECT_EQ(x[0], 1.0f);
  EXPECT_FLOAT_EQ(x[4 + 2], 0.20f);
  EXPECT_FLOAT_EQ(x[4 + 3], 1.0f);  // qw of identity
  // slot 1: item 2 with the quaternion's sign flipped
  EXPECT_EQ(x[11 + 2], 1.0f);
  EXPECT_FLOAT_EQ(x[11 + 4 + 0], 0.01f);
  EXPECT_FLOAT_EQ(x[11 + 4 + 3], 0.5f);
  EXPECT_FLOAT_EQ(x[11 + 4 + 4], -0.5f);
  EXPECT_FLOAT_EQ(x[22 + 2], static_cast<float>(std::cos(0.8)));
  EXPECT_FLOAT_EQ(x[22 + 3], static_cast<float>(std::sin(0.8)));
  // θ and θ + π are the same parallel-jaw grasp.
  ActionFeatures flipped = a;
  flipped.theta_rad += M_PI;
  EXPECT_TRUE(builder.dense(s, flipped).isApprox(x, 1e-6f));
}

// The length unit divides every length and nothing else (p_g, counts, one-hot, quaternion, angle).
TEST(Features, LengthUnitScalesLengthsOnly) {
  std::mt19937_64 rng(8);
  for (const FeatureKind kind : {FeatureKind::Simple, FeatureKind::Stack, FeatureKind::Complete}) {
    FeatureSpec metres{kind, 6, 4};
    FeatureSpec centimetres = metres;
    centimetres.length_unit_m = 0.01;
    FeatureBuilder in_m(metres), in_cm(centimetres);
    const PileState s = randomState(rng, 6, 4);
    const ActionFeatures a = candidatesFor(rng, s)[1];
    const Eigen::VectorXf xm = in_m.dense(s, a), xc = in_cm.dense(s, a);
    ASSERT_EQ(xm.size(), xc.size());
    std::vector<bool> length(xm.size(), false);
    if (kind == FeatureKind::Complete) {
      for (int k = 0; k < 4; ++k) {
        for (int c = 0; c < 3; ++c) length[k * 13 + 6 + c] = true;  // x, y, z of slot k
      }
      length[52 + 0] = length[52 + 1] = length[52 + 4] = true;    // x, y, depth
    } else {
      for (int i = 0; i < 24; ++i) length[i] = true;                // z_i e_i
      length[24 + 0] = length[24 + 2] = true;                       // depth, target z
      if (kind == FeatureKind::Stack) length[24 + 3] = true;        // below the top
    }
    for (int i = 0; i < xm.size(); ++i) {
      if (length[i]) {
        EXPECT_NEAR(xc[i], 100.0f * xm[i], 1e-4f * std::max(1.0f, std::abs(xc[i]))) << toString(kind) << " entry " << i;
      } else {
        EXPECT_EQ(xc[i], xm[i]) << toString(kind) << " entry " << i;
      }
    }
    EXPECT_GT((xc - xm).cwiseAbs().maxCoeff(), 0.1f) << toString(kind);  // some length was non-zero
  }
  for (const double bad : {0.0, -0.01, static_cast<double>(NAN), static_cast<double>(INFINITY)}) {
    FeatureSpec spec{FeatureKind::Simple, 5, 2};
    spec.length_unit_m = bad;
    EXPECT_THROW(spec.validate(), std::invalid_argument) << bad;
  }
}

TEST(Features, BadInputThrows) {
  FeatureBuilder builder(FeatureSpec{FeatureKind::Simple, 5, 2});
  PileState s;
  s.items = {pose(7, 0, 0, 0.1)};
  EXPECT_THROW(builder.build(s, {action(7, 0, 0, 0, 0, 0.5)}), std::invalid_argument);  // id outside catalog
  s.items = {pose(1, 0, 0, 0.1), pose(2, 0, 0, 0.1), pose(3, 0, 0, 0.1)};
  EXPECT_THROW(builder.build(s, {action(1, 0, 0, 0, 0, 0.5)}), std::invalid_argument);  // too many items
  s.items = {pose(1, 0, 0, 0.1)};
  EXPECT_THROW(builder.build(s, {action(2, 0, 0, 0, 0, 0.5)}), std::invalid_argument);  // target not in state
  s.items = {pose(1, 0, 0, NAN)};
  EXPECT_THROW(builder.build(s, {action(1, 0, 0, 0, 0, 0.5)}), std::invalid_argument);
}

// Batch of several states with several candidates each.
FeatureBatch randomBatch(FeatureBuilder& builder, std::mt19937_64& rng, int states) {
  FeatureBatch batch;
  batch.clear(builder.spec().stateDim(), builder.spec().actionDim());
  for (int i = 0; i < states; ++i) {
    const PileState s = randomState(rng, builder.spec().catalog_size, 1 + i % builder.spec().max_items);
    const int index = builder.addState(batch, s);
    for (const ActionFeatures& a : candidatesFor(rng, s)) {
      builder.addSample(batch, index, a, FeatureBuilder::target(s.items.data(), static_cast<int>(s.items.size()), a.item_id));
    }
  }
  return batch;
}

// Dense reference of the documented parameter layout.
Eigen::VectorXf denseForward(const QModel& model, const Eigen::MatrixXf& x) {
  const ModelShape& sh = model.shape();
  const Eigen::VectorXf& p = model.parameters();
  const int d = sh.inputDim();
  if (sh.kind == ModelKind::Linear) {
    return (p.head(d).transpose() * x).transpose().array() + p[d];
  }
  int o = 0;
  const Eigen::Map<const Eigen::MatrixXf> W1(p.data(), sh.hidden1, d);
  o += sh.hidden1 * d;
  const Eigen::Map<const Eigen::VectorXf> b1(p.data() + o, sh.hidden1);
  o += sh.hidden1;
  const Eigen::Map<const Eigen::MatrixXf> W2(p.data() + o, sh.hidden2, sh.hidden1);
  o += sh.hidden2 * sh.hidden1;
  const Eigen::Map<const Eigen::VectorXf> b2(p.data() + o, sh.hidden2);
  o += sh.hidden2;
  const Eigen::Map<const Eigen::VectorXf> w3(p.data() + o, sh.hidden2);
  o += sh.hidden2;
  const Eigen::MatrixXf h1 = ((W1 * x).colwise() + b1).cwiseMax(0.0f);
  const Eigen::MatrixXf h2 = ((W2 * h1).colwise() + b2).cwiseMax(0.0f);
  return (h2.transpose() * w3).array() + p[o];
}

struct ModelCase {
  FeatureKind features;
  ModelKind model;
};

class ModelTest : public ::testing::TestWithParam<ModelCase> {};

TEST_P(ModelTest, SparseForwardMatchesDenseReference) {
  std::mt19937_64 rng(11);
  FeatureBuilder builder(FeatureSpec{GetParam().features, 12, 4});
  const FeatureBatch batch = randomBatch(builder, rng, 6);
  QModel model(ModelShape{GetParam().model, builder.spec().stateDim(), builder.spec().actionDim(), 200, 10});
  model.initialize(rng);
  // Non-zero biases so they are exercised too.
  std::normal_distribution<float> normal(0.0f, 0.3f);
  for (int i = 0; i < model.parameterCount(); ++i) {
    if (model.parameters()[i] == 0.0f) model.parameters()[i] = normal(rng);
  }
  Eigen::VectorXf q;
  model.forward(batch, q);
  const Eigen::VectorXf reference = denseForward(model, batch.dense());
  ASSERT_EQ(q.size(), reference.size());
  for (int j = 0; j < q.size(); ++j) EXPECT_NEAR(q[j], reference[j], 1e-4 * (1.0 + std::abs(reference[j]))) << j;
}

// L = sum_j c_j q_j; backward(c) must equal dL/dθ by central differences on every
// parameter that the batch touches (small net) or on a random subset (200-10).
void gradientCheck(ModelCase c, int hidden1, int hidden2, int catalog, int max_items, int checked) {
  std::mt19937_64 rng(5);
  FeatureBuilder builder(FeatureSpec{c.features, catalog, max_items});
  const FeatureBatch batch = randomBatch(builder, rng, 5);
  QModel model(ModelShape{c.model, builder.spec().stateDim(), builder.spec().actionDim(), hidden1, hidden2});
  model.initialize(rng);
  std::normal_distribution<float> normal(0.0f, 0.2f);
  for (int i = 0; i < model.parameterCount(); ++i) model.parameters()[i] += normal(rng);
  Eigen::VectorXf weights(batch.samples());
  for (int j = 0; j < weights.size(); ++j) weights[j] = normal(rng) * 5.0f;
  auto loss = [&]() {
    Eigen::VectorXf q;
    model.forward(batch, q);
    return static_cast<double>(q.cast<double>().dot(weights.cast<double>()));
  };
  loss();
  Eigen::VectorXf gradient;
  model.backward(batch, weights, gradient);
  ASSERT_EQ(gradient.size(), model.parameterCount());
  // Indices to check: all non-zero-gradient ones plus a sample of the rest.
  std::vector<int> indices;
  const int n = model.parameterCount();
  if (checked >= n) {
    for (int i = 0; i < n; ++i) indices.push_back(i);
  } else {
    std::uniform_int_distribution<int> pick(0, n - 1);
    for (int i = 0; i < n; ++i) {
      if (gradient[i] != 0.0f && static_cast<int>(indices.size()) < checked / 2) indices.push_back(i);
    }
    while (static_cast<int>(indices.size()) < checked) indices.push_back(pick(rng));
  }
  const float eps = 2e-3f;
  int mismatches = 0, nonzero = 0;
  for (int i : indices) {
    const float saved = model.parameters()[i];
    model.parameters()[i] = saved + eps;
    const double plus = loss();
    model.parameters()[i] = saved - eps;
    const double minus = loss();
    model.parameters()[i] = saved;
    const double fd = (plus - minus) / (2.0 * eps);
    if (gradient[i] != 0.0f) ++nonzero;
    if (std::abs(fd - gradient[i]) > 2e-3 + 1e-2 * std::abs(fd)) ++mismatches;
  }
  // A ReLU kink within eps of a parameter may spoil an occasional difference; none expected.
  EXPECT_LE(mismatches, static_cast<int>(indices.size()) / 200) << "of " << indices.size();
  EXPECT_GT(nonzero, static_cast<int>(indices.size()) / 10);
}

TEST_P(ModelTest, GradientMatchesFiniteDifferencesSmallNet) { gradientCheck(GetParam(), 7, 4, 6, 3, 1 << 30); }
TEST_P(ModelTest, GradientMatchesFiniteDifferences200x10) { gradientCheck(GetParam(), 200, 10, 20, 4, 3000); }

TEST_P(ModelTest, SparseSgdStepEqualsDenseGradientStep) {
  std::mt19937_64 rng(17);
  FeatureBuilder builder(FeatureSpec{GetParam().features, 15, 5});
  const FeatureBatch batch = randomBatch(builder, rng, 7);
  const ModelShape shape{GetParam().model, builder.spec().stateDim(), builder.spec().actionDim(), 40, 6};
  QModel sparse(shape), dense(shape);
  sparse.initialize(rng);
  dense.setParameters(sparse.parameters());
  Eigen::VectorXf dq = Eigen::VectorXf::Random(batch.samples());
  Eigen::VectorXf q, gradient;
  dense.forward(batch, q);
  dense.backward(batch, dq, gradient);
  auto sgd = makeOptimizer(OptimizerConfig{OptimizerKind::Sgd}, dense.parameterCount());
  sgd->step(dense.parameters(), gradient, 0.05);
  sparse.forward(batch, q);
  sparse.applySgdStep(batch, dq, 0.05);
  EXPECT_GT((sparse.parameters() - QModel(shape).parameters()).squaredNorm(), 0.0f);
  for (int i = 0; i < sparse.parameterCount(); ++i) {
    ASSERT_NEAR(sparse.parameters()[i], dense.parameters()[i], 1e-6f * (1.0f + std::abs(dense.parameters()[i]))) << i;
  }
}

// Dense double-precision reference of q and of d(sum_j c_j q_j)/dθ for the documented layout,
// from the dense feature matrix (every input column, zeros included).
struct DenseReference {
  Eigen::VectorXd q;
  Eigen::VectorXd gradient;
};

DenseReference denseReference(const QModel& model, const Eigen::MatrixXd& x, const Eigen::VectorXd& c) {
  const ModelShape& sh = model.shape();
  const Eigen::VectorXd p = model.parameters().cast<double>();
  const int d = sh.inputDim();
  DenseReference out;
  out.gradient = Eigen::VectorXd::Zero(p.size());
  if (sh.kind == ModelKind::Linear) {
    out.q = (p.head(d).transpose() * x).transpose().array() + p[d];
    out.gradient.head(d) = x * c;
    out.gradient[d] = c.sum();
    return out;
  }
  const int h1 = sh.hidden1, h2 = sh.hidden2;
  int o = 0;
  const Eigen::Map<const Eigen::MatrixXd> W1(p.data(), h1, d);
  o += h1 * d;
  const int o_b1 = o;
  const Eigen::Map<const Eigen::VectorXd> b1(p.data() + o, h1);
  o += h1;
  const int o_W2 = o;
  const Eigen::Map<const Eigen::MatrixXd> W2(p.data() + o, h2, h1);
  o += h2 * h1;
  const int o_b2 = o;
  const Eigen::Map<const Eigen::VectorXd> b2(p.data() + o, h2);
  o += h2;
  const int o_w3 = o;
  const Eigen::Map<const Eigen::VectorXd> w3(p.data() + o, h2);
  o += h2;
  const Eigen::MatrixXd z1 = (W1 * x).colwise() + b1;
  const Eigen::MatrixXd a1 = z1.cwiseMax(0.0);
  const Eigen::MatrixXd z2 = (W2 * a1).colwise() + b2;
  const Eigen::MatrixXd a2 = z2.cwiseMax(0.0);
  out.q = (a2.transpose() * w3).array() + p[o];
  const Eigen::MatrixXd D2 = ((w3 * c.transpose()).array() * (z2.array() > 0.0).cast<double>()).matrix();
  const Eigen::MatrixXd D1 = ((W2.transpose() * D2).array() * (z1.array() > 0.0).cast<double>()).matrix();
  Eigen::Map<Eigen::MatrixXd>(out.gradient.data(), h1, d) = D1 * x.transpose();
  out.gradient.segment(o_b1, h1) = D1.rowwise().sum();
  Eigen::Map<Eigen::MatrixXd>(out.gradient.data() + o_W2, h2, h1) = D2 * a1.transpose();
  out.gradient.segment(o_b2, h2) = D2.rowwise().sum();
  out.gradient.segment(o_w3, h2) = a2 * c;
  out.gradient[o] = c.sum();
  return out;
}

// The sparse float path (forward, evaluate, backward, backwardSparse on a reused buffer)
// against the dense double reference on random inputs. The model is float32, so agreement
// is to float rounding (~1e-6 relative), not to 1e-12.
TEST_P(ModelTest, SparsePathMatchesDenseDoubleReferenceForQAndGradient) {
  std::mt19937_64 rng(23);
  FeatureBuilder builder(FeatureSpec{GetParam().features, 30, 10});
  // 200-10 as used; 13-29 exercises the vector tails and several output groups of the kernels.
  for (const auto& [hidden1, hidden2] : {std::pair{200, 10}, std::pair{13, 29}}) {
    SCOPED_TRACE(testing::Message() << "hidden " << hidden1 << "-" << hidden2);
    const ModelShape shape{GetParam().model, builder.spec().stateDim(), builder.spec().actionDim(), hidden1, hidden2};
    QModel model(shape);
    model.initialize(rng);
    std::normal_distribution<float> normal(0.0f, 0.1f);
    for (int i = 0; i < model.parameterCount(); ++i) model.parameters()[i] += normal(rng);
    Eigen::VectorXf reused = Eigen::VectorXf::Zero(model.parameterCount());  // as DqnAgent keeps it
    for (int round = 0; round < 3; ++round) {
      const FeatureBatch batch = randomBatch(builder, rng, 12);
      Eigen::VectorXf c(batch.samples());
      for (int j = 0; j < c.size(); ++j) c[j] = normal(rng) * 10.0f;
      const DenseReference ref = denseReference(model, batch.dense().cast<double>(), c.cast<double>());

      Eigen::VectorXf q_eval, q, gradient;
      model.evaluate(batch, q_eval);
      model.forward(batch, q);
      model.backward(batch, c, gradient);
      ASSERT_EQ(q.size(), ref.q.size());
      for (int j = 0; j < q.size(); ++j) {
        EXPECT_NEAR(q[j], ref.q[j], 1e-5 * (1.0 + std::abs(ref.q[j]))) << "forward, sample " << j;
        EXPECT_NEAR(q_eval[j], ref.q[j], 1e-5 * (1.0 + std::abs(ref.q[j]))) << "evaluate, sample " << j;
      }
      const double scale = ref.gradient.cwiseAbs().maxCoeff();
      ASSERT_GT(scale, 0.0);
      int nonzero = 0;
      for (int i = 0; i < model.parameterCount(); ++i) {
        if (ref.gradient[i] == 0.0) {
          // Untouched inputs (and dead units) give exact zeros, not rounding noise.
          ASSERT_EQ(gradient[i], 0.0f) << i;
        } else {
          ++nonzero;
          ASSERT_NEAR(gradient[i], ref.gradient[i], 1e-5 * scale + 1e-5 * std::abs(ref.gradient[i])) << i;
        }
      }
      EXPECT_GT(nonzero, model.parameterCount() / 50);
      // The buffer-reusing path gives the same numbers as backward().
      model.backwardSparse(batch, c, reused);
      for (int i = 0; i < model.parameterCount(); ++i) ASSERT_EQ(reused[i], gradient[i]) << "round " << round << ", " << i;
      model.clearStateGradient(batch, reused);
      EXPECT_EQ(reused.head(shape.state_dim * (shape.kind == ModelKind::Mlp ? shape.hidden1 : 1)).cwiseAbs().maxCoeff(), 0.0f);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, ModelTest,
                         ::testing::Values(ModelCase{FeatureKind::Simple, ModelKind::Linear},
                                           ModelCase{FeatureKind::Simple, ModelKind::Mlp},
                                           ModelCase{FeatureKind::Complete, ModelKind::Linear},
                                           ModelCase{FeatureKind::Complete, ModelKind::Mlp},
                                           ModelCase{FeatureKind::Pile, ModelKind::Mlp},
                                           ModelCase{FeatureKind::Local, ModelKind::Mlp}),
                         [](const auto& info) {
                           return std::string(toString(info.param.features)) + "_" + toString(info.param.model);
                         });

TEST(Model, InitializationIsSeededAndScaled) {
  QModel a(ModelShape{ModelKind::Mlp, 960, 3, 200, 10});
  QModel b(ModelShape{ModelKind::Mlp, 960, 3, 200, 10});
  std::mt19937_64 r1(3), r2(3);
  a.initialize(r1);
  b.initialize(r2);
  EXPECT_EQ(a.parameters(), b.parameters());
  const auto W1 = a.layer1Weights();
  const double sd = std::sqrt(W1.squaredNorm() / W1.size());
  EXPECT_NEAR(sd, std::sqrt(2.0 / 963), 0.02 * std::sqrt(2.0 / 963));  // He
  EXPECT_EQ(a.layer1Bias().squaredNorm(), 0.0f);
  EXPECT_THROW(a.setParameters(Eigen::VectorXf::Zero(3)), std::invalid_argument);
}

// f(x) = 0.5 sum_i a_i (x_i - c_i)^2, gradient a .* (x - c).
TEST(Optimizer, SgdStepIsExactOnQuadratic) {
  const Eigen::VectorXf a = (Eigen::VectorXf(3) << 1.0f, 2.0f, 4.0f).finished();
  const Eigen::VectorXf c = (Eigen::VectorXf(3) << 1.0f, -2.0f, 0.5f).finished();
  auto sgd = makeOptimizer(OptimizerConfig{OptimizerKind::Sgd}, 3);
  Eigen::VectorXf x = Eigen::VectorXf::Zero(3);
  const Eigen::VectorXf g0 = a.cwiseProduct(x - c);
  sgd->step(x, g0, 0.1);
  EXPECT_TRUE(x.isApprox(-0.1f * g0));
  for (int i = 0; i < 200; ++i) sgd->step(x, a.cwiseProduct(x - c), 0.1);
  EXPECT_TRUE(x.isApprox(c, 1e-5f));
  EXPECT_EQ(sgd->stepCount(), 201);
  // Momentum 0.5 from x = 0: v1 = g0, x1 = -lr g0; v2 = 0.5 g0 + g(x1).
  OptimizerConfig mc{OptimizerKind::Sgd};
  mc.momentum = 0.5;
  auto momentum = makeOptimizer(mc, 3);
  Eigen::VectorXf y = Eigen::VectorXf::Zero(3);
  momentum->step(y, g0, 0.1);
  const Eigen::VectorXf g1 = a.cwiseProduct(y - c);
  momentum->step(y, g1, 0.1);
  EXPECT_TRUE(y.isApprox(-0.1f * g0 - 0.1f * (0.5f * g0 + g1)));
}

// Adam over a size that is not a multiple of the vector width against a double evaluation
// of the same formula, several steps, some gradients exactly zero.
TEST(Optimizer, AdamMatchesReferenceFormulaOverManySteps) {
  const int n = 37;
  OptimizerConfig config{OptimizerKind::Adam};
  auto adam = makeOptimizer(config, n);
  std::mt19937_64 rng(9);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Eigen::VectorXf x(n);
  for (int i = 0; i < n; ++i) x[i] = normal(rng);
  Eigen::VectorXd xr = x.cast<double>(), m = Eigen::VectorXd::Zero(n), v = Eigen::VectorXd::Zero(n);
  const double lr = 0.01;
  for (int t = 1; t <= 5; ++t) {
    Eigen::VectorXf g(n);
    for (int i = 0; i < n; ++i) g[i] = (i % 4 == t % 4) ? 0.0f : normal(rng);
    adam->step(x, g, lr);
    const Eigen::VectorXd gd = g.cast<double>();
    m = config.beta1 * m + (1.0 - config.beta1) * gd;
    v = config.beta2 * v + (1.0 - config.beta2) * gd.cwiseProduct(gd);
    const double c1 = 1.0 - std::pow(config.beta1, t), c2 = 1.0 - std::pow(config.beta2, t);
    xr.array() -= lr * (m.array() / c1) / ((v.array() / c2).sqrt() + config.epsilon);
  }
  for (int i = 0; i < n; ++i) EXPECT_NEAR(x[i], xr[i], 1e-5 * (1.0 + std::abs(xr[i]))) << i;
}

TEST(Optimizer, AdamFirstStepIsLearningRateTimesSignAndConverges) {
  const Eigen::VectorXf a = (Eigen::VectorXf(3) << 1.0f, 20.0f, 0.05f).finished();
  const Eigen::VectorXf c = (Eigen::VectorXf(3) << 1.0f, -2.0f, 0.5f).finished();
  auto adam = makeOptimizer(OptimizerConfig{OptimizerKind::Adam}, 3);
  Eigen::VectorXf x = Eigen::VectorXf::Zero(3);
  adam->step(x, a.cwiseProduct(x - c), 0.01);
  // m̂ = g, v̂ = g²: the first step is lr * sign(g) whatever the curvature.
  EXPECT_NEAR(x[0], 0.01f, 1e-6f);
  EXPECT_NEAR(x[1], -0.01f, 1e-6f);
  EXPECT_NEAR(x[2], 0.01f, 1e-6f);
  for (int i = 0; i < 5000; ++i) adam->step(x, a.cwiseProduct(x - c), 0.01);
  EXPECT_TRUE(x.isApprox(c, 1e-2f)) << x.transpose();
  EXPECT_EQ(adam->stateVectors().size(), 2u);
  EXPECT_THROW(adam->step(x, Eigen::VectorXf::Zero(4), 0.01), std::invalid_argument);
  OptimizerConfig bad;
  bad.beta1 = 1.0;
  EXPECT_THROW(makeOptimizer(bad, 3), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
