// Tests of the LCM edge: struct <-> message round trips through the generated types and
// their byte encoding, every validation rejection with its reason, garbage bytes rejected.
#include "transport/messages.hpp"

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <utility>

namespace deepbin::transport {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

PileState twoItemPile() {
  PileState s;
  s.episode_id = 7;
  s.step_index = 3;
  ItemPose a;
  a.item_id = 4;
  a.position_m = {0.01, -0.02, 0.035};
  a.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  ItemPose b;
  b.item_id = 11;
  b.position_m = {-0.03, 0.04, 0.012};
  s.items = {a, b};
  return s;
}

StepResult someResult() {
  StepResult r;
  r.action_kind = GraspAction::Kind::OracleRemove;
  r.target_item_id = 4;
  r.grasp_succeeded = true;
  r.removed_ids = {4};
  r.fell_out_ids = {9, 2};
  r.reward = 1.0 - 20.0;
  r.settle.sim_s = 0.42;
  r.settle.hit_cap = false;
  r.settle.max_penetration_m = 0.0007;
  r.done = true;
  r.termination = Termination::CrateEmpty;
  return r;
}

template <class Message>
Message reencode(const Message& msg, const ValidationLimits& limits = {}) {
  const std::vector<std::uint8_t> bytes = encodeMessage(msg, limits);
  Decoded<Message> d = decodeMessage<Message>(bytes.data(), bytes.size(), limits);
  EXPECT_TRUE(d) << d.error;
  return *d.message;
}

// Expects `reason` to contain `fragment` (the field and value that were wrong).
void expectReason(const std::string& reason, const std::string& fragment) {
  EXPECT_NE(reason.find(fragment), std::string::npos) << "reason '" << reason << "' lacks '" << fragment << "'";
}

TEST(Messages, PileStateRoundTripThroughBytes) {
  const PileState in = twoItemPile();
  const pile_state_t msg = reencode(toMessage(in, 3, 0xfedcba9876543210ULL, 123456789));
  EXPECT_EQ(msg.utime, 123456789);
  EXPECT_EQ(msg.worker_id, 3);
  EXPECT_EQ(static_cast<std::uint64_t>(msg.catalog_hash), 0xfedcba9876543210ULL);
  const PileState out = fromMessage(msg, {12});
  EXPECT_EQ(out.episode_id, 7);
  EXPECT_EQ(out.step_index, 3);
  ASSERT_EQ(out.items.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(out.items[i].item_id, in.items[i].item_id);
    EXPECT_EQ(out.items[i].position_m, in.items[i].position_m);  // bit-exact
    EXPECT_EQ(out.items[i].orientation.coeffs(), in.items[i].orientation.coeffs());
  }
}

TEST(Messages, ActionRoundTripKeepsKindAndGrasp) {
  GraspAction a;
  a.kind = GraspAction::Kind::Grasp;
  a.item_id = 5;
  a.x_m = 0.01;
  a.y_m = -0.02;
  a.theta_rad = 1.25;
  a.depth_m = 0.04;
  a.p_grasp = 0.83;
  const grasp_action_t msg = reencode(toMessage(a, {99, 2, 8, 4}, 17));
  EXPECT_EQ(headerOf(msg).worker_id, 2);
  EXPECT_EQ(headerOf(msg).episode_id, 8);
  EXPECT_EQ(headerOf(msg).step_index, 4);
  EXPECT_EQ(msg.grasp.grasp_index, 17);
  const GraspAction b = fromMessage(msg);
  EXPECT_EQ(b.kind, a.kind);
  EXPECT_EQ(b.item_id, 5);
  EXPECT_EQ(b.x_m, a.x_m);
  EXPECT_EQ(b.theta_rad, a.theta_rad);
  EXPECT_EQ(b.p_grasp, a.p_grasp);
  a.kind = GraspAction::Kind::OracleRemove;
  EXPECT_EQ(fromMessage(reencode(toMessage(a, {1, 0, 0, 0}))).kind, GraspAction::Kind::OracleRemove);
  a.kind = GraspAction::Kind::NoCandidate;
  a.item_id = -1;  // no item for NO_CANDIDATE
  EXPECT_EQ(fromMessage(reencode(toMessage(a, {1, 0, 0, 0}))).kind, GraspAction::Kind::NoCandidate);
}

TEST(Messages, StepResultRoundTrip) {
  const StepResult in = someResult();
  const step_result_t msg = reencode(toMessage(in, {5, 1, 7, 3}, 0.013));
  EXPECT_EQ(int{msg.termination}, int{step_result_t::CRATE_EMPTY});
  EXPECT_DOUBLE_EQ(msg.step_wall_s, 0.013);
  const StepResult out = fromMessage(msg);
  EXPECT_EQ(out.action_kind, in.action_kind);
  EXPECT_EQ(out.target_item_id, 4);
  EXPECT_TRUE(out.grasp_succeeded);
  EXPECT_EQ(out.reward, -19.0);
  EXPECT_EQ(out.removed_ids, in.removed_ids);
  EXPECT_EQ(out.fell_out_ids, in.fell_out_ids);
  EXPECT_TRUE(out.done);
  EXPECT_EQ(out.termination, Termination::CrateEmpty);
  EXPECT_EQ(out.settle.sim_s, 0.42);
  EXPECT_EQ(out.settle.max_penetration_m, 0.0007);
}

TEST(Messages, CandidatesRoundTrip) {
  std::vector<PlannedGrasp> in(3);
  for (int i = 0; i < 3; ++i) {
    in[i].grasp.item_id = i * 2;
    in[i].grasp.p_grasp = 0.1 * i;
    in[i].grasp.theta_rad = 0.3 * i;
    in[i].grasp_index = 10 + i;
  }
  const std::vector<PlannedGrasp> out = fromMessage(reencode(toMessage(in, {1, 0, 2, 5})));
  ASSERT_EQ(out.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out[i].grasp.item_id, i * 2);
    EXPECT_EQ(out[i].grasp.p_grasp, 0.1 * i);
    EXPECT_EQ(out[i].grasp_index, 10 + i);
    EXPECT_EQ(out[i].grasp.kind, GraspAction::Kind::Grasp);
  }
}

// A grasp approached 35 degrees off vertical (jaw axis along y, approach tilted towards +x).
GraspAction tiltedGrasp() {
  GraspAction a;
  a.kind = GraspAction::Kind::Grasp;
  a.item_id = 3;
  a.x_m = 0.012;
  a.y_m = -0.021;
  a.theta_rad = 0.5 * EIGEN_PI;
  a.depth_m = 0.037;
  a.p_grasp = 0.61;
  a.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.61, Eigen::Vector3d::UnitY()) *
                                             Eigen::AngleAxisd(0.5 * EIGEN_PI, Eigen::Vector3d::UnitZ()));
  a.opening_m = 0.0317;
  return a;
}

// The closed gripper pushing an item 7 cm along a horizontal direction.
GraspAction somePush() {
  GraspAction a;
  a.kind = GraspAction::Kind::Push;
  a.item_id = 2;
  a.x_m = -0.04;
  a.y_m = 0.013;
  a.theta_rad = 0.3;
  a.depth_m = 0.011;
  a.p_grasp = 0.0;
  a.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  a.opening_m = 0.0;
  a.push_direction = Eigen::Vector3d(0.6, -0.8, 0.0);
  a.push_length_m = 0.07;
  return a;
}

void expectSameAction(const GraspAction& out, const GraspAction& in) {
  EXPECT_EQ(out.kind, in.kind);
  EXPECT_EQ(out.item_id, in.item_id);
  EXPECT_EQ(out.x_m, in.x_m);
  EXPECT_EQ(out.y_m, in.y_m);
  EXPECT_EQ(out.theta_rad, in.theta_rad);
  EXPECT_EQ(out.depth_m, in.depth_m);
  EXPECT_EQ(out.p_grasp, in.p_grasp);
  EXPECT_EQ(out.gripper_orientation.coeffs(), in.gripper_orientation.coeffs());  // bit-exact
  EXPECT_EQ(out.opening_m, in.opening_m);
  if (in.kind == GraspAction::Kind::Push) {
    EXPECT_EQ(out.push_direction, in.push_direction);
    EXPECT_EQ(out.push_length_m, in.push_length_m);
  } else {
    EXPECT_EQ(out.push_length_m, 0.0);
  }
}

TEST(Messages, TiltedGraspAndPushActionsRoundTripExactly) {
  const GraspAction tilted = tiltedGrasp();
  const grasp_action_t tilted_msg = reencode(toMessage(tilted, {5, 1, 9, 2}, 23), {4});
  EXPECT_EQ(int{tilted_msg.kind}, int{grasp_action_t::GRASP});
  EXPECT_EQ(int{tilted_msg.grasp.kind}, int{grasp_candidate_t::GRASP});
  EXPECT_EQ(tilted_msg.grasp.orientation[0], tilted.gripper_orientation.w());  // w x y z order
  EXPECT_EQ(tilted_msg.grasp.orientation[2], tilted.gripper_orientation.y());
  EXPECT_EQ(tilted_msg.grasp.push_direction[0], 0.0);  // a grasp carries no push
  EXPECT_EQ(tilted_msg.grasp.push_length_m, 0.0);
  expectSameAction(fromMessage(tilted_msg, {4}), tilted);

  const GraspAction push = somePush();
  const grasp_action_t push_msg = reencode(toMessage(push, {5, 1, 9, 3}), {4});
  EXPECT_EQ(int{push_msg.kind}, int{grasp_action_t::PUSH});
  EXPECT_EQ(int{push_msg.grasp.kind}, int{grasp_candidate_t::PUSH});
  EXPECT_EQ(push_msg.grasp.push_direction[1], -0.8);
  EXPECT_EQ(push_msg.grasp.push_length_m, 0.07);
  expectSameAction(fromMessage(push_msg, {4}), push);
}

TEST(Messages, TiltedGraspAndPushCandidatesRoundTripExactly) {
  std::vector<PlannedGrasp> in(3);
  in[0].grasp = tiltedGrasp();
  in[0].grasp_index = 7;
  in[1].grasp = somePush();
  in[1].grasp_index = -1;
  in[2].grasp.item_id = 0;  // a plain top-down grasp with the defaults
  in[2].grasp.p_grasp = 0.25;
  in[2].grasp_index = 0;
  const grasp_candidates_t msg = reencode(toMessage(in, {1, 0, 2, 5}), {4});
  EXPECT_EQ(int{msg.candidates[0].kind}, int{grasp_candidate_t::GRASP});
  EXPECT_EQ(int{msg.candidates[1].kind}, int{grasp_candidate_t::PUSH});
  const std::vector<PlannedGrasp> out = fromMessage(msg, {4});
  ASSERT_EQ(out.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    expectSameAction(out[i].grasp, in[i].grasp);
    EXPECT_EQ(out[i].grasp_index, in[i].grasp_index);
  }
}

TEST(Validation, MalformedPushesAndTiltedGraspsAreRejectedNamingTheField) {
  const grasp_action_t push = toMessage(somePush(), {1, 0, 2, 1});
  const grasp_action_t grasp = toMessage(tiltedGrasp(), {1, 0, 2, 1});
  ASSERT_EQ(validationError(push, {4}), "");
  ASSERT_EQ(validationError(grasp, {4}), "");

  grasp_action_t m = push;
  m.grasp.push_direction[1] = kNaN;
  expectReason(validationError(m), "grasp_action_t.grasp.push_direction[1] = nan is not finite");
  m = push;
  m.grasp.push_direction[0] = 0.6;
  m.grasp.push_direction[1] = 0.0;
  m.grasp.push_direction[2] = -0.8;  // unit, but not horizontal
  expectReason(validationError(m), "grasp_action_t.grasp.push_direction = (0.6, 0, -0.8) is not a horizontal unit vector");
  m = push;
  m.grasp.push_direction[0] = 1.2;  // horizontal, not unit
  expectReason(validationError(m), "grasp_action_t.grasp.push_direction = (1.2, -0.8, 0) is not a horizontal unit vector");
  m = push;
  m.grasp.push_direction[0] = m.grasp.push_direction[1] = 0.0;
  expectReason(validationError(m), "push_direction = (0, 0, 0) is not a horizontal unit vector");

  for (const auto& [length, shown] : {std::pair{0.0, "0"}, std::pair{-0.05, "-0.05"}, std::pair{0.51, "0.51"}}) {
    m = push;
    m.grasp.push_length_m = length;
    expectReason(validationError(m), std::string("grasp_action_t.grasp.push_length_m = ") + shown + " is outside (0, 0.5]");
  }
  m = push;
  m.grasp.push_length_m = kNaN;
  expectReason(validationError(m), "grasp_action_t.grasp.push_length_m = nan is not finite");
  m = push;
  m.grasp.p_grasp = 0.4;
  expectReason(validationError(m), "grasp_action_t.grasp.p_grasp = 0.4 must be 0 for a push");

  m = grasp;
  m.grasp.kind = 2;
  expectReason(validationError(m), "grasp_action_t.grasp.kind = 2 is not a known candidate kind (GRASP 0, PUSH 1)");
  m = grasp;
  m.kind = 4;
  expectReason(validationError(m), "grasp_action_t.kind = 4 is not a known action kind");
  m = push;
  m.grasp.kind = grasp_candidate_t::GRASP;  // PUSH action carrying a grasp
  expectReason(validationError(m), "grasp_action_t.kind = 3 does not match grasp.kind = 0");
  m = grasp;
  m.kind = grasp_action_t::PUSH;  // PUSH action carrying a grasp candidate
  expectReason(validationError(m), "grasp_action_t.kind = 3 does not match grasp.kind = 0");
  m = grasp;
  m.grasp.kind = grasp_candidate_t::PUSH;  // GRASP action carrying a push
  expectReason(validationError(m), "grasp_action_t.kind = 0 does not match grasp.kind = 1");

  m = grasp;
  m.grasp.orientation[0] *= 1.0001;
  expectReason(validationError(m), "grasp_action_t.grasp.orientation has norm");
  m = grasp;
  for (double& c : m.grasp.orientation) c = 0.0;
  expectReason(validationError(m), "grasp_action_t.grasp.orientation has norm 0, not a unit quaternion");
  m = grasp;
  m.grasp.orientation[3] = kNaN;
  expectReason(validationError(m), "grasp_action_t.grasp.orientation[3] = nan is not finite");
  m = push;
  m.grasp.orientation[1] = std::numeric_limits<double>::infinity();
  expectReason(validationError(m), "grasp_action_t.grasp.orientation[1] = inf is not finite");

  m = grasp;
  m.grasp.opening_m = -0.001;
  expectReason(validationError(m), "grasp_action_t.grasp.opening_m = -0.001 is outside [0, 1]");
  m = grasp;
  m.grasp.opening_m = kNaN;
  expectReason(validationError(m), "grasp_action_t.grasp.opening_m = nan is not finite");

  m = grasp;
  m.grasp.push_direction[0] = 1.0;  // a grasp carrying a push direction
  expectReason(validationError(m), "grasp_action_t.grasp: a grasp carries push_direction (1, 0, 0)");
  m = grasp;
  m.grasp.push_length_m = 0.05;  // or a push length
  expectReason(validationError(m), "push_length_m 0.05; both must be 0");

  // The same checks guard the candidate list, naming the candidate.
  std::vector<PlannedGrasp> planned(2);
  planned[0].grasp = tiltedGrasp();
  planned[1].grasp = somePush();
  const grasp_candidates_t good = toMessage(planned, {1, 0, 0, 0});
  grasp_candidates_t c = good;
  c.candidates[1].push_direction[2] = 0.5;
  expectReason(validationError(c), "grasp_candidates_t.candidates[1].push_direction = (0.6, -0.8, 0.5) is not a horizontal");
  c = good;
  c.candidates[0].kind = -1;
  expectReason(validationError(c), "grasp_candidates_t.candidates[0].kind = -1 is not a known candidate kind");
  c = good;
  c.candidates[0].orientation[2] += 0.01;
  expectReason(validationError(c), "grasp_candidates_t.candidates[0].orientation has norm");
  c = good;
  c.candidates[1].push_length_m = 0.0;
  expectReason(validationError(c), "grasp_candidates_t.candidates[1].push_length_m = 0 is outside (0, 0.5]");

  // Conversion refuses to build a malformed push, and decoding refuses one from the wire.
  GraspAction bad = somePush();
  bad.push_length_m = -0.01;
  EXPECT_THROW(toMessage(bad, {1, 0, 0, 0}), MessageError);
  bad = somePush();
  bad.push_direction = Eigen::Vector3d(0.0, 0.0, 1.0);
  EXPECT_THROW(toMessage(bad, {1, 0, 0, 0}), MessageError);
  m = push;
  m.grasp.push_direction[0] = kNaN;
  EXPECT_THROW(fromMessage(m), MessageError);
}

TEST(Validation, StepResultOfAPushValidatesAndRoundTrips) {
  StepResult r;
  r.action_kind = GraspAction::Kind::Push;
  r.target_item_id = 2;
  r.grasp_succeeded = false;
  r.reward = 0.0;
  const step_result_t msg = reencode(toMessage(r, {1, 0, 4, 6}, 0.02), {4});
  EXPECT_EQ(int{msg.action_kind}, int{grasp_action_t::PUSH});
  EXPECT_EQ(validationError(msg, {4}), "");
  EXPECT_EQ(fromMessage(msg, {4}).action_kind, GraspAction::Kind::Push);
  EXPECT_EQ(actionKindFromCode(grasp_action_t::PUSH), GraspAction::Kind::Push);
  step_result_t m = msg;
  m.target_item_id = 4;  // a push names its item like a grasp does
  expectReason(validationError(m, {4}), "step_result_t.target_item_id = 4 is out of range");
  m = msg;
  m.action_kind = grasp_action_t::PUSH + 1;
  expectReason(validationError(m), "step_result_t.action_kind = 4 is not a known action kind");
}

TEST(Messages, EnumCodesMatchTheMessageConstants) {
  for (Termination t : {Termination::NotDone, Termination::CrateEmpty, Termination::NoCandidate,
                        Termination::NoRemovalStreak, Termination::PhysicsFailure, Termination::StepLimit}) {
    EXPECT_EQ(terminationFromCode(terminationCode(t)), t);
  }
  EXPECT_EQ(int{terminationCode(Termination::NoRemovalStreak)}, int{step_result_t::NO_REMOVAL_STREAK});
  EXPECT_EQ(int{actionKindCode(GraspAction::Kind::OracleRemove)}, int{grasp_action_t::ORACLE_REMOVE});
  EXPECT_THROW(terminationFromCode(9), MessageError);
  EXPECT_THROW(actionKindFromCode(-1), MessageError);
}

TEST(Validation, PileStateRejections) {
  const pile_state_t good = toMessage(twoItemPile(), 0, 1, 1);
  EXPECT_EQ(validationError(good, {12}), "");

  pile_state_t m = good;
  m.num_items = 3;
  expectReason(validationError(m), "pile_state_t.num_items = 3 but items has 2 entries");

  m = good;
  m.items.resize(65, good.items[0]);
  m.num_items = 65;
  expectReason(validationError(m), "num_items = 65 exceeds the limit 64");

  m = good;
  m.num_items = -1;
  expectReason(validationError(m), "num_items = -1 is negative");

  expectReason(validationError(good, {11}), "items[1].item_id = 11 is out of range for the catalog (0 .. 10)");
  m = good;
  m.items[0].item_id = -2;
  expectReason(validationError(m), "items[0].item_id = -2");

  m = good;
  m.items[1].item_id = m.items[0].item_id;
  expectReason(validationError(m), "appears twice");

  m = good;
  m.items[1].position_m[2] = kNaN;
  expectReason(validationError(m), "items[1].position_m = (-0.03, 0.04, nan) is not finite");

  m = good;
  m.items[0].orientation_wxyz[3] = std::numeric_limits<double>::infinity();
  expectReason(validationError(m), "items[0].orientation_wxyz[3] = inf is not finite");

  m = good;
  m.items[0].orientation_wxyz[0] *= 1.00001;  // norm off by ~1e-5
  expectReason(validationError(m), "items[0].orientation_wxyz has norm");
  m = good;
  m.items[1].orientation_wxyz[0] = 1.0 + 5e-7;  // within the 1e-6 tolerance
  EXPECT_EQ(validationError(m), "");

  m = good;
  m.step_index = -4;
  expectReason(validationError(m), "pile_state_t.step_index = -4 is negative");
}

// Issue #27: a finite but absurd position (an item at x = 1e250 m crashed the planner in FCL)
// is refused by every message type, against the crate's workspace when the process knows it.
TEST(Validation, PositionsOutsideTheWorkspaceAreRejectedNamingTheFieldAndTheBox) {
  const pile_state_t good = toMessage(twoItemPile(), 0, 1, 1);
  pile_state_t m = good;
  m.items[1].position_m[0] = 1e250;
  expectReason(validationError(m), "pile_state_t.items[1].position_m = (1e+250, 0.04, 0.012) m is outside the workspace");
  const std::vector<std::uint8_t> bytes = [&] {
    std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
    m.encode(b.data(), 0, static_cast<int>(b.size()));
    return b;
  }();
  const Decoded<pile_state_t> decoded = decodeMessage<pile_state_t>(bytes.data(), bytes.size(), {12});
  EXPECT_FALSE(decoded);
  expectReason(decoded.error, "outside the workspace");

  // The default crate's workspace: |x|, |y| <= 0.075 + 0.002 + 0.15, -0.152 <= z <= 0.6.
  const ValidationLimits crate = limitsFor(12, CrateConfig{});
  EXPECT_NEAR(crate.workspace.max().x(), 0.227, 1e-12);
  EXPECT_NEAR(crate.workspace.min().z(), -0.152, 1e-12);
  EXPECT_NEAR(crate.workspace.max().z(), 0.60, 1e-12);
  m = good;
  m.items[0].position_m[1] = 0.22;
  EXPECT_EQ(validationError(m, crate), "");
  m.items[0].position_m[1] = 0.23;
  expectReason(validationError(m, crate), "items[0].position_m = (0.01, 0.23, 0.035) m is outside the workspace");
  EXPECT_EQ(validationError(m), "") << "without a crate, the largest crate's workspace applies";
  m.items[0].position_m[2] = 9.0;
  expectReason(validationError(m), "outside the workspace");
  // A larger crate has a larger workspace.
  m.items[0].position_m[2] = 0.8;
  EXPECT_EQ(validationError(m, limitsFor(12, CrateConfig{0.3, 0.002})), "");

  GraspAction a;
  a.item_id = 3;
  a.p_grasp = 0.5;
  grasp_action_t action = toMessage(a, {1, 0, 0, 0});
  action.grasp.depth_m = -0.5;
  expectReason(validationError(action, crate), "grasp_action_t.grasp.(x_m, y_m, depth_m) = (0, 0, -0.5) m is outside");
  action.grasp.depth_m = 0.0;
  action.grasp.theta_rad = 1e6;
  expectReason(validationError(action, crate), "grasp_action_t.grasp.theta_rad = 1000000 is outside");

  grasp_candidates_t candidates = toMessage(std::vector<PlannedGrasp>{{a, 2}}, {1, 0, 0, 0});
  candidates.candidates[0].x_m = -1e250;
  expectReason(validationError(candidates), "grasp_candidates_t.candidates[0].(x_m, y_m, depth_m) = (-1e+250, 0, 0) m");
  candidates.candidates[0].x_m = 0.0;
  candidates.candidates[0].grasp_index = 1 << 21;
  expectReason(validationError(candidates), "grasp_index = 2097152 is outside [-1, 1048576]");
}

TEST(Validation, HeadersAndStepResultsAreBoundedAndIdsDistinct) {
  pile_state_t state = toMessage(twoItemPile(), 0, 1, 1);
  state.worker_id = kMaxWorkerId + 1;
  expectReason(validationError(state), "pile_state_t.worker_id = 1048577 exceeds the limit 1048576");
  state.worker_id = 0;
  state.episode_id = kMaxEpisodeId + 1;
  expectReason(validationError(state), "episode_id = 281474976710657 exceeds the limit");
  state.episode_id = 0;
  state.step_index = kMaxStepIndex + 1;
  expectReason(validationError(state), "step_index = 1048577 exceeds the limit");
  state.step_index = 0;
  state.utime = std::numeric_limits<std::int64_t>::min();  // not bounded: old logs replay
  EXPECT_EQ(validationError(state), "");

  const step_result_t good = toMessage(someResult(), {1, 0, 0, 0}, 0.01);
  step_result_t r = good;
  r.reward = 1e9;
  expectReason(validationError(r), "step_result_t.reward = 1000000000 is outside [-64000, 64000]");
  r = good;
  r.settle_sim_s = -1.0;
  expectReason(validationError(r), "step_result_t.settle_sim_s = -1 is outside [0, 10000]");
  r = good;
  r.step_wall_s = 1e300;
  expectReason(validationError(r), "step_result_t.step_wall_s = 1e+300 is outside");
  r = good;
  r.max_penetration_m = 50.0;
  expectReason(validationError(r, limitsFor(-1, CrateConfig{})), "step_result_t.max_penetration_m = 50 is outside");
  r = good;
  r.fell_out_ids = {9, 9};
  expectReason(validationError(r), "step_result_t.fell_out_ids[1] = 9 appears twice");
  r = good;
  r.fell_out_ids = {9, 4};
  expectReason(validationError(r), "step_result_t.removed_ids[0] = 4 is in fell_out_ids too");
}

sim_info_t someSimInfo() {
  sim_info_t info;
  info.utime = 5;
  info.worker_id = 1;
  info.episode_id = 3;
  info.step_index = 0;
  info.base_seed = -7;  // the bits of a large unsigned seed
  info.pile_seed = 99;
  info.items_per_episode = 10;
  info.catalog_hash = 1234;
  info.catalog_dir = "../shared/meshes/random_objects";
  return info;
}

TEST(Validation, SimInfoIsValidatedAndDecodedSafely) {
  const sim_info_t good = someSimInfo();
  EXPECT_EQ(validationError(good), "");
  const sim_info_t back = reencode(good);
  EXPECT_EQ(back.catalog_dir, good.catalog_dir);
  EXPECT_EQ(back.pile_seed, good.pile_seed);

  sim_info_t m = good;
  m.items_per_episode = 0;
  expectReason(validationError(m), "sim_info_t.items_per_episode = 0 is outside [1, 64]");
  m.items_per_episode = 65;
  expectReason(validationError(m), "items_per_episode = 65 is outside [1, 64]");
  m = good;
  m.step_index = 2;
  expectReason(validationError(m), "sim_info_t.step_index = 2 must be 0");
  m = good;
  m.catalog_dir = "a\nb";
  expectReason(validationError(m), "catalog_dir has a control byte 0x0a at offset 1");
  m = good;
  m.catalog_dir = std::string(kMaxCatalogDirBytes + 1, 'x');
  expectReason(validationError(m), "catalog_dir is 4097 bytes long, over the limit 4096");
  EXPECT_THROW(encodeMessage(m), MessageError);

  // A string length the generated decoder would trust (0, negative, huge) is refused first.
  std::vector<std::uint8_t> bytes = encodeMessage(good);
  const std::size_t length_at = 8 + 8 + 4 + 8 + 4 + 8 + 8 + 4 + 8;
  for (const std::uint32_t length : {0u, 0xffffffffu, 0x7fffffffu, 5000u}) {
    std::vector<std::uint8_t> hostile = bytes;
    for (int k = 0; k < 4; ++k) hostile[length_at + k] = static_cast<std::uint8_t>(length >> (24 - 8 * k));
    const Decoded<sim_info_t> d = decodeMessage<sim_info_t>(hostile.data(), hostile.size());
    EXPECT_FALSE(d) << length;
    expectReason(d.error, "catalog_dir's length");
  }
  // The string's terminator must be a NUL (the generated decoder skips it unread).
  std::vector<std::uint8_t> unterminated = bytes;
  unterminated[length_at + 4 + good.catalog_dir.size()] = '$';
  const Decoded<sim_info_t> d = decodeMessage<sim_info_t>(unterminated.data(), unterminated.size());
  EXPECT_FALSE(d);
  expectReason(d.error, "catalog_dir does not end with its NUL (byte 0x24 at offset");
}

TEST(Validation, ActionRejections) {
  GraspAction a;
  a.item_id = 3;
  a.p_grasp = 0.5;
  const grasp_action_t good = toMessage(a, {1, 0, 2, 1});
  EXPECT_EQ(validationError(good, {4}), "");

  grasp_action_t m = good;
  m.kind = 7;
  expectReason(validationError(m), "grasp_action_t.kind = 7 is not a known action kind");
  m = good;
  m.grasp.p_grasp = 1.5;
  expectReason(validationError(m), "grasp_action_t.grasp.p_grasp = 1.5 is outside [0, 1]");
  m = good;
  m.grasp.p_grasp = -0.1;
  expectReason(validationError(m), "p_grasp = -0.1 is outside [0, 1]");
  m = good;
  m.grasp.x_m = kNaN;
  expectReason(validationError(m), "grasp_action_t.grasp.x_m = nan is not finite");
  m = good;
  m.grasp.p_grasp = kNaN;
  expectReason(validationError(m), "p_grasp = nan is not finite");
  expectReason(validationError(good, {3}), "grasp_action_t.grasp.item_id = 3 is out of range for the catalog (0 .. 2)");
  m = good;
  m.worker_id = -1;
  expectReason(validationError(m), "grasp_action_t.worker_id = -1 is negative");

  // Conversion refuses to build a malformed message.
  a.depth_m = kNaN;
  EXPECT_THROW(toMessage(a, {1, 0, 0, 0}), MessageError);
  EXPECT_THROW(fromMessage(m), MessageError);
}

TEST(Validation, CandidatesRejections) {
  std::vector<PlannedGrasp> in(2);
  in[0].grasp.item_id = 1;
  in[1].grasp.item_id = 2;
  const grasp_candidates_t good = toMessage(in, {1, 0, 0, 0});
  grasp_candidates_t m = good;
  m.num_candidates = 1;
  expectReason(validationError(m), "grasp_candidates_t.num_candidates = 1 but candidates has 2 entries");
  m = good;
  m.candidates.resize(70, good.candidates[0]);
  m.num_candidates = 70;
  expectReason(validationError(m), "num_candidates = 70 exceeds the limit 64");
  m = good;
  m.candidates[1].theta_rad = kNaN;
  expectReason(validationError(m), "candidates[1].theta_rad = nan is not finite");
  m = good;
  m.candidates[0].p_grasp = 2.0;
  expectReason(validationError(m), "candidates[0].p_grasp = 2 is outside [0, 1]");
  expectReason(validationError(good, {2}), "candidates[1].item_id = 2 is out of range");
  std::vector<PlannedGrasp> too_many(65);
  EXPECT_THROW(toMessage(too_many, {1, 0, 0, 0}), MessageError);
}

TEST(Validation, StepResultRejections) {
  const step_result_t good = toMessage(someResult(), {1, 0, 0, 0}, 0.0);
  EXPECT_EQ(validationError(good, {10}), "");
  step_result_t m = good;
  m.num_fell_out = 5;
  expectReason(validationError(m), "step_result_t.num_fell_out = 5 but fell_out_ids has 2 entries");
  m = good;
  m.num_removed = 0;
  expectReason(validationError(m), "step_result_t.num_removed = 0 but removed_ids has 1 entries");
  expectReason(validationError(good, {5}), "step_result_t.fell_out_ids[0] = 9 is out of range");
  m = good;
  m.reward = kNaN;
  expectReason(validationError(m), "step_result_t.reward = nan is not finite");
  m = good;
  m.termination = 42;
  expectReason(validationError(m), "step_result_t.termination = 42 is not a known termination");
  m = good;
  m.episode_done = false;
  expectReason(validationError(m), "contradicts termination");
  m = good;
  m.action_kind = 5;
  expectReason(validationError(m), "step_result_t.action_kind = 5");
}

TEST(Decoding, GarbageAndTruncatedBytesAreRejectedNotCrashes) {
  std::mt19937_64 rng(12345);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::uint8_t> junk(static_cast<std::size_t>(trial));
    for (auto& b : junk) b = static_cast<std::uint8_t>(byte(rng));
    EXPECT_FALSE(decodeMessage<pile_state_t>(junk.data(), junk.size()));
    EXPECT_FALSE(decodeMessage<grasp_action_t>(junk.data(), junk.size()));
    EXPECT_FALSE(decodeMessage<step_result_t>(junk.data(), junk.size()));
    EXPECT_FALSE(decodeMessage<grasp_candidates_t>(junk.data(), junk.size()));
  }
  EXPECT_FALSE(decodeMessage<pile_state_t>(nullptr, 0));

  // Every truncation of a valid message is rejected.
  const std::vector<std::uint8_t> bytes = encodeMessage(toMessage(someResult(), {1, 0, 0, 0}, 0.0));
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    Decoded<step_result_t> d = decodeMessage<step_result_t>(bytes.data(), n);
    EXPECT_FALSE(d) << "truncated to " << n;
    EXPECT_FALSE(d.error.empty());
  }
  std::vector<std::uint8_t> longer = bytes;
  longer.push_back(0);
  expectReason(decodeMessage<step_result_t>(longer.data(), longer.size()).error, "1 trailing bytes");

  // The bytes of another type are recognised by the fingerprint.
  expectReason(decodeMessage<pile_state_t>(bytes.data(), bytes.size()).error, "fingerprint");
}

// A message with the right fingerprint but a hostile count: must be refused before the
// generated decoder resizes a vector to it.
TEST(Decoding, HostileCountsAreRefusedBeforeDecoding) {
  std::vector<std::uint8_t> bytes = encodeMessage(toMessage(twoItemPile(), 0, 1, 1));
  const std::size_t count_offset = 8 + 8 + 4 + 8 + 4 + 8;
  for (std::int32_t hostile : {-1, 65, 1000000000, std::numeric_limits<std::int32_t>::min()}) {
    std::vector<std::uint8_t> b = bytes;
    const auto u = static_cast<std::uint32_t>(hostile);
    b[count_offset] = static_cast<std::uint8_t>(u >> 24);
    b[count_offset + 1] = static_cast<std::uint8_t>(u >> 16);
    b[count_offset + 2] = static_cast<std::uint8_t>(u >> 8);
    b[count_offset + 3] = static_cast<std::uint8_t>(u);
    Decoded<pile_state_t> d = decodeMessage<pile_state_t>(b.data(), b.size());
    EXPECT_FALSE(d);
    expectReason(d.error, "pile_state_t.num_items = " + std::to_string(hostile));
  }
  // Same for the second array of step_result_t, whose offset depends on the first count.
  std::vector<std::uint8_t> r = encodeMessage(toMessage(someResult(), {1, 0, 0, 0}, 0.0));
  const std::size_t fell_out_offset = 8 + 24 + 1 + 4 + 1 + 8 + 4 + 4 * 1;
  r[fell_out_offset] = 0x7f;
  expectReason(decodeMessage<step_result_t>(r.data(), r.size()).error, "step_result_t.num_fell_out = ");
}

TEST(Decoding, ValidationAppliesToDecodedMessages) {
  pile_state_t m = toMessage(twoItemPile(), 0, 1, 1);
  m.items[0].orientation_wxyz[0] = 3.0;  // bypass toMessage's check; encode raw
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  expectReason(decodeMessage<pile_state_t>(bytes.data(), bytes.size()).error, "not a unit quaternion");
  EXPECT_THROW(encodeMessage(m), MessageError);
}

// Through a real LCM instance (in-process memq://): publish a message, receive the raw
// buffer, decode it with the edge's decoder.
struct RawCollector {
  std::vector<std::vector<std::uint8_t>> buffers;
  void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    const auto* p = static_cast<const std::uint8_t*>(rbuf->data);
    buffers.emplace_back(p, p + rbuf->data_size);
  }
};

TEST(Decoding, PublishedOverMemqDecodesToTheSameState) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  RawCollector collector;
  lcm.subscribe(kPileStateChannel, &RawCollector::onMessage, &collector);
  const pile_state_t sent = toMessage(twoItemPile(), 6, 42, 5);
  ASSERT_EQ(lcm.publish(kPileStateChannel, &sent), 0);
  lcm.publish(kPileStateChannel, "junk", 4);
  while (lcm.handleTimeout(10) > 0) {
  }
  ASSERT_EQ(collector.buffers.size(), 2u);
  Decoded<pile_state_t> d = decodeMessage<pile_state_t>(collector.buffers[0].data(), collector.buffers[0].size());
  ASSERT_TRUE(d) << d.error;
  EXPECT_EQ(d.message->worker_id, 6);
  EXPECT_EQ(d.message->catalog_hash, 42);
  EXPECT_EQ(fromMessage(*d.message).items[1].item_id, 11);
  EXPECT_FALSE(decodeMessage<pile_state_t>(collector.buffers[1].data(), collector.buffers[1].size()));
}

}  // namespace
}  // namespace deepbin::transport
