// PlannerServer without processes: three boxes with synthetic grasps, pile states as encoded
// bytes, the replies captured. A state is answered with exactly the planner's own candidates and
// its ids; a re-sent state gets the same reply unplanned; malformed, another worker's and
// another catalog's states get no reply.
#include "planner_service/planner_server.hpp"

#include "planner/planner_scenes.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

namespace deepbin::planner_service {
namespace {

using namespace std::chrono_literals;
namespace tx = deepbin::transport;
using test::boxItem;
using test::centredGrasp;
using test::pileOf;
using test::poseAt;

constexpr std::uint64_t kCatalogHash = 0x5eed;
constexpr double kHeights_m[3] = {0.030, 0.025, 0.020};

Catalog boxes() {
  Catalog catalog;
  for (int i = 0; i < 3; ++i) catalog.items.push_back(boxItem("box" + std::to_string(i), {0.03, 0.03, kHeights_m[i]}));
  return catalog;
}

/// Per box: grasps closing 3 cm along x, then along y, p_g falling from 0.9.
GraspDatabase boxGrasps() {
  GraspDatabase db;
  db.fc90 = 0.01;
  for (int i = 0; i < 3; ++i) {
    ItemGrasps item;
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d axis = k % 2 == 0 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      item.grasps.push_back(centredGrasp(axis, 0.03, 0.9 - 0.05 * k, {0.0, 0.0, 0.002 * (k / 2)}));
    }
    db.items.push_back(item);
  }
  return db;
}

PlannerConfig topDownGraspsOnly() {
  PlannerConfig config;
  config.max_approach_tilt_deg = 0.0;
  config.pushes = false;
  return config;
}

PileState boxesOnTheFloor(std::int64_t episode, int step) {
  return pileOf({poseAt(0, {-0.04, -0.04, 0.5 * kHeights_m[0]}), poseAt(1, {0.04, 0.0, 0.5 * kHeights_m[1]}),
                 poseAt(2, {-0.03, 0.05, 0.5 * kHeights_m[2]})},
                episode, step);
}

std::vector<std::uint8_t> encoded(const PileState& state, int worker, std::uint64_t catalog_hash = kCatalogHash) {
  return tx::encodeMessage(tx::toMessage(state, worker, catalog_hash, 123));
}

std::vector<std::uint8_t> rawEncode(const deepbin::pile_state_t& msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  EXPECT_GT(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), 0);
  return bytes;
}

struct Harness {
  explicit Harness(int worker_filter = -1)
      : catalog(boxes()), database(boxGrasps()),
        planner(catalog, database, ParallelJawGripper{}, CrateConfig{}, topDownGraspsOnly()),
        server(planner, SearchMode::Heuristic, worker_filter, static_cast<int>(catalog.items.size()), kCatalogHash,
               [this](const deepbin::grasp_candidates_t& reply) { replies.push_back(reply); },
               [this] { return now; }) {}
  StateVerdict send(const std::vector<std::uint8_t>& bytes) { return server.onPileState(bytes.data(), bytes.size()); }

  Catalog catalog;
  GraspDatabase database;
  CandidatePlanner planner;
  Clock::time_point now = Clock::time_point{} + 1000s;
  std::vector<deepbin::grasp_candidates_t> replies;
  PlannerServer server;
};

TEST(PlannerServer, AnswersAStateWithThePlannersOwnCandidatesAndTheStatesIds) {
  Harness h;
  const PileState state = boxesOnTheFloor(8, 2);
  EXPECT_EQ(h.send(encoded(state, 5)).outcome, StateOutcome::Planned);
  ASSERT_EQ(h.replies.size(), 1u);
  const deepbin::grasp_candidates_t& reply = h.replies[0];
  EXPECT_EQ(reply.worker_id, 5);
  EXPECT_EQ(reply.episode_id, 8);
  EXPECT_EQ(reply.step_index, 2);
  // The same candidates, in the same order, as a planner of its own on the decoded state.
  CandidatePlanner direct(h.catalog, h.database, ParallelJawGripper{}, CrateConfig{}, topDownGraspsOnly());
  const PileState decoded = tx::fromMessage(tx::toMessage(state, 5, kCatalogHash, 123));
  const std::vector<Candidate> expected = direct.plan(decoded, SearchMode::Heuristic);
  ASSERT_FALSE(expected.empty());
  const std::vector<tx::PlannedGrasp> got = tx::fromMessage(reply);
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].grasp.item_id, expected[i].action.item_id) << i;
    EXPECT_EQ(got[i].grasp_index, expected[i].grasp_index) << i;
    EXPECT_EQ(got[i].grasp.x_m, expected[i].action.x_m) << i;
    EXPECT_EQ(got[i].grasp.y_m, expected[i].action.y_m) << i;
    EXPECT_EQ(got[i].grasp.theta_rad, expected[i].action.theta_rad) << i;
    EXPECT_EQ(got[i].grasp.p_grasp, expected[i].action.p_grasp) << i;
  }
  EXPECT_EQ(h.server.planned(), 1u);
}

TEST(PlannerServer, ResentStateGetsTheSameReplyWithoutPlanningAgain) {
  Harness h;
  const std::vector<std::uint8_t> bytes = encoded(boxesOnTheFloor(8, 2), 5);
  EXPECT_EQ(h.send(bytes).outcome, StateOutcome::Planned);
  EXPECT_EQ(h.send(bytes).outcome, StateOutcome::ReplyResent);
  ASSERT_EQ(h.replies.size(), 2u);
  EXPECT_EQ(h.server.planned(), 1u);
  EXPECT_EQ(h.server.answeredFromCache(), 1u);
  deepbin::grasp_candidates_t first = h.replies[0], second = h.replies[1];
  first.utime = second.utime = 0;  // (the re-send is stamped anew)
  EXPECT_EQ(tx::encodeMessage(first), tx::encodeMessage(second));
  // Another worker's state at the same episode and step is planned for that worker.
  EXPECT_EQ(h.send(encoded(boxesOnTheFloor(8, 2), 6)).outcome, StateOutcome::Planned);
  EXPECT_EQ(h.replies.back().worker_id, 6);
}

TEST(PlannerServer, MalformedStatesAreRejectedWithAReasonAndNotAnswered) {
  Harness h;
  const deepbin::pile_state_t good = tx::toMessage(boxesOnTheFloor(8, 2), 5, kCatalogHash, 123);
  deepbin::pile_state_t nan_pose = good;
  nan_pose.items[1].position_m[2] = std::numeric_limits<double>::quiet_NaN();
  deepbin::pile_state_t unknown_item = good;
  unknown_item.items[0].item_id = 3;  // the catalog has ids 0 .. 2
  // Issue #27: finite, so once accepted, and it crashed the planner in FCL (SIGSEGV).
  deepbin::pile_state_t far_away = good;
  far_away.items[1].position_m[0] = 1e250;
  deepbin::pile_state_t beyond_the_crate = good;  // inside the largest crate's workspace, not this one's
  beyond_the_crate.items[2].position_m[1] = 0.5;
  std::vector<std::uint8_t> wrong_version = rawEncode(good);
  wrong_version[7] ^= 0x01;  // the type fingerprint
  std::vector<std::uint8_t> truncated = rawEncode(good);
  truncated.resize(truncated.size() - 9);
  struct Case {
    const char* what;
    std::vector<std::uint8_t> bytes;
    const char* reason_names;
  };
  const std::vector<Case> cases = {
      {"NaN pose", rawEncode(nan_pose), "items[1].position_m = (0.04, 0, nan) is not finite"},
      {"item at 1e250 m", rawEncode(far_away), "items[1].position_m = (1e+250, 0, 0.0125) m is outside the workspace"},
      {"item beyond the crate", rawEncode(beyond_the_crate), "items[2].position_m = (-0.03, 0.5, 0.01) m is outside"},
      {"unknown item", rawEncode(unknown_item), "items[0].item_id = 3"},
      {"wrong version", wrong_version, "fingerprint"},
      {"truncated", truncated, "pile_state_t"},
  };
  for (const Case& c : cases) {
    const StateVerdict verdict = h.send(c.bytes);
    EXPECT_EQ(verdict.outcome, StateOutcome::Malformed) << c.what;
    EXPECT_NE(verdict.reason.find(c.reason_names), std::string::npos) << c.what << ": " << verdict.reason;
  }
  EXPECT_TRUE(h.replies.empty());
  EXPECT_EQ(h.server.planned(), 0u);
  EXPECT_EQ(h.server.rejections().count("malformed pile state rejected"), cases.size());
  // ... and the planner is still there for the next good state.
  EXPECT_EQ(h.send(rawEncode(good)).outcome, StateOutcome::Planned);
  EXPECT_EQ(h.replies.size(), 1u);
}

TEST(PlannerServer, StatesOfAnotherWorkerOrCatalogAreNotAnswered) {
  Harness h(5);  // serves worker 5 only
  EXPECT_EQ(h.send(encoded(boxesOnTheFloor(8, 2), 6)).outcome, StateOutcome::ForeignWorker);
  const StateVerdict other_catalog = h.send(encoded(boxesOnTheFloor(8, 2), 5, kCatalogHash + 1));
  EXPECT_EQ(other_catalog.outcome, StateOutcome::OtherCatalog);
  EXPECT_NE(other_catalog.reason.find("catalog_hash"), std::string::npos) << other_catalog.reason;
  EXPECT_TRUE(h.replies.empty());
  EXPECT_EQ(h.server.rejections().count("pile state of another worker ignored"), 1u);
  EXPECT_EQ(h.server.rejections().count("pile state for another catalog rejected"), 1u);
  EXPECT_EQ(h.send(encoded(boxesOnTheFloor(8, 2), 5)).outcome, StateOutcome::Planned);
}

}  // namespace
}  // namespace deepbin::planner_service
