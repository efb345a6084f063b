// The fuzz checks that go past the decoder: an accepted message is handed to the code that
// consumes it in the processes, on a small world built once per process (the first
// kWorldItems built-in items, their jaw grasp database, the default config):
//   planner_state:  bytes -> PlannerServer::onPileState (decode, validate, CandidatePlanner::plan, reply)
//   sim_action:     bytes -> decode, validate -> PileSim::step on a 3-item pile placed (not dropped)
//   agent_messages: framed messages -> decode, validate -> AgentCoordinator's handlers and tick(),
//                   with the rules greedy_highest and random
// Each returns Accepted when the consumer acted on the input, Rejected for a clean refusal, and
// throws PropertyViolation when what it did breaks a promise (an invalid reply, a non-finite
// pose, an action for no candidate). Shared by the libFuzzer targets and ctest (fuzz_targets.hpp).
#pragma once

#include "fuzz/fuzz_checks.hpp"

#include "agent/agent_coordinator.hpp"
#include "graspdb/grasp_database.hpp"
#include "planner/candidate_planner.hpp"
#include "planner_service/planner_server.hpp"
#include "policy/policy.hpp"
#include "sim/pile_sim.hpp"

#include <chrono>
#include <cmath>
#include <set>

namespace deepbin::fuzz {

/// Items of the consumers' world: the first this many of the built-in catalog (ids 0 .. 5).
inline constexpr int kWorldItems = 6;

/// The consumers' read-only world: catalog, grasp database and config, built once.
struct ConsumerWorld {
  Catalog catalog;
  GraspDatabase database;
  RunConfig config;
  transport::ValidationLimits limits;  // the catalog's size and the default crate's workspace
};

inline const ConsumerWorld& consumerWorld() {
  static const ConsumerWorld world = [] {
    ConsumerWorld w;
    Catalog builtin = builtinCatalog();
    w.catalog.items.assign(builtin.items.begin(), builtin.items.begin() + kWorldItems);
    w.config.sim.items_per_episode = 3;  // (the simulator needs that many items in the catalog)
    w.database = buildGraspDatabase(w.catalog, w.config.gripper, w.config.grasps, 1);
    w.limits = transport::limitsFor(kWorldItems, w.config.sim.crate);
    return w;
  }();
  return world;
}

/// Items 0, 2 and 4 of the world resting on the crate floor, 5 cm apart (placed, not dropped).
inline PileState smallPile(std::int64_t episode_id = 0) {
  const ConsumerWorld& world = consumerWorld();
  PileState state;
  state.episode_id = episode_id;
  for (int k = 0; k < 3; ++k) {
    const int id = 2 * k;
    const Eigen::AlignedBox3d bounds = world.catalog.items[static_cast<std::size_t>(id)].bounds();
    state.items.push_back(ItemPose{id, Eigen::Vector3d(-0.05 + 0.05 * k, 0.01 * k, -bounds.min().z() + 0.0005),
                                   Eigen::Quaterniond::Identity()});
  }
  return state;
}

/// Every pose of `state` finite, a unit quaternion and inside the workspace.
inline void requireSanePile(const PileState& state, const transport::ValidationLimits& limits, const char* what) {
  for (const ItemPose& pose : state.items) {
    require(pose.position_m.allFinite() && pose.orientation.coeffs().allFinite(), std::string(what) + ": a non-finite pose");
    require(limits.workspace.contains(pose.position_m), std::string(what) + ": an item outside the workspace");
    require(std::abs(pose.orientation.norm() - 1.0) < 1e-6, std::string(what) + ": not a unit quaternion");
  }
}

// ---------------------------------------------------------------------------------------
// planner_state

inline Outcome checkPlannerState(const std::uint8_t* data, std::size_t size) {
  struct Harness {
    const ConsumerWorld& world = consumerWorld();
    CandidatePlanner planner{world.catalog, world.database, world.config.gripper, world.config.sim.crate,
                             world.config.planner};
    std::vector<deepbin::grasp_candidates_t> replies;
    planner_service::PlannerServer server{planner, SearchMode::Heuristic, -1, kWorldItems, world.catalog.hash(),
                                          [this](const deepbin::grasp_candidates_t& r) { replies.push_back(r); }};
  };
  static Harness h;
  h.replies.clear();
  const planner_service::StateVerdict verdict = h.server.onPileState(data, size);
  using planner_service::StateOutcome;
  if (verdict.outcome != StateOutcome::Planned && verdict.outcome != StateOutcome::ReplyResent) {
    require(!verdict.reason.empty(), "a refused pile state without a reason");
    require(h.replies.empty(), "a refused pile state was answered");
    return Outcome::Rejected;
  }
  require(h.replies.size() == 1, "an answered pile state got no single reply");
  const auto state = transport::decodeMessage<deepbin::pile_state_t>(data, size, h.world.limits);
  require(state.message.has_value(), "a pile state the planner answered does not decode");
  const std::vector<std::uint8_t> reply = transport::encodeMessage(h.replies[0], h.world.limits);
  const auto again = transport::decodeMessage<deepbin::grasp_candidates_t>(reply.data(), reply.size(), h.world.limits);
  require(again.message.has_value(), "the planner's reply fails its own validation: " + again.error);
  std::set<int> ids;
  for (const auto& item : state.message->items) ids.insert(item.item_id);
  for (const auto& c : h.replies[0].candidates) require(ids.count(c.item_id) == 1, "a candidate for an item not in the pile");
  require(h.replies[0].episode_id == state.message->episode_id && h.replies[0].step_index == state.message->step_index,
          "the reply does not carry the state's episode and step");
  return Outcome::Accepted;
}

// ---------------------------------------------------------------------------------------
// sim_action

inline Outcome checkSimAction(const std::uint8_t* data, std::size_t size) {
  const ConsumerWorld& world = consumerWorld();
  static PileSim sim(world.catalog, world.config.sim, world.config.gripper);
  const auto decoded = transport::decodeMessage<deepbin::grasp_action_t>(data, size, world.limits);
  if (!decoded) return Outcome::Rejected;
  const GraspAction action = transport::fromMessage(*decoded.message, world.limits);
  const PileState before = smallPile(decoded.message->episode_id);
  sim.placeItems(before.items, before.episode_id);
  StepResult result;
  try {
    result = sim.step(action);
  } catch (const InvalidAction& refused) {
    require(std::strlen(refused.what()) > 0, "InvalidAction without a reason");
    return Outcome::Rejected;
  }
  require(std::isfinite(result.reward), "a step's reward is not finite");
  std::set<int> ids;
  for (const ItemPose& p : before.items) ids.insert(p.item_id);
  for (int id : result.removed_ids) require(ids.count(id) == 1, "a removed item that was not in the pile");
  for (int id : result.fell_out_ids) require(ids.count(id) == 1, "a fallen item that was not in the pile");
  // What the simulator process would publish must pass validation.
  const transport::MessageHeader header = transport::headerOf(*decoded.message);
  try {
    (void)transport::encodeMessage(transport::toMessage(result, header, 0.0), world.limits);
    if (result.termination != Termination::PhysicsFailure) {
      requireSanePile(sim.state(), world.limits, "the pile after a step");
      (void)transport::encodeMessage(transport::toMessage(sim.state(), 0, world.catalog.hash(), 1), world.limits);
    }
  } catch (const transport::MessageError& error) {
    throw PropertyViolation(std::string("the simulator's output fails validation: ") + error.what());
  }
  return Outcome::Accepted;
}

// ---------------------------------------------------------------------------------------
// agent_messages

/// Input framing of agent_messages: repeated [kind byte][length, 2 bytes little-endian][bytes];
/// kind % 3 selects pile_state_t (0), grasp_candidates_t (1) or step_result_t (2).
inline std::string agentFrame(int kind, const std::vector<std::uint8_t>& bytes) {
  std::string out;
  out.push_back(static_cast<char>(kind));
  out.push_back(static_cast<char>(bytes.size() & 0xff));
  out.push_back(static_cast<char>((bytes.size() >> 8) & 0xff));
  out.append(bytes.begin(), bytes.end());
  return out;
}

/// A fresh agent (worker 0, 3 episodes, a hand-moved clock) with `policy` that has seen the
/// small pile's first state; then each framed message of the input, decoded and validated as
/// deepbin_agent does, goes to its handler, and tick() runs after each. Every action it sends
/// must be a valid message naming an item of the pile state it answers. Returns how many
/// messages were handled.
inline int runAgentOn(const std::string& policy, const std::uint8_t* data, std::size_t size) {
  const ConsumerWorld& world = consumerWorld();
  static const std::filesystem::path dir = scratchDir("agent");
  agent::AgentOptions options;
  options.policy = policy;
  options.episodes = 3;
  options.out_dir = dir.string();
  auto now = agent::Clock::time_point{} + std::chrono::hours(1);
  std::vector<agent::PendingAction> sent;
  agent::AgentCoordinator coordinator(
      options, "memq://", makeNonLearningPolicy(options.policy),
      [&sent](int, const agent::PendingAction& a) { sent.push_back(a); }, nullptr, world.catalog.hash(),
      [&now] { return now; });
  coordinator.start();
  coordinator.onPileState(0, world.catalog.hash(), smallPile());
  std::map<agent::StepKey, std::set<int>> items_of_state{{{0, 0}, {0, 2, 4}}};
  int handled = 0;
  for (std::size_t at = 0; at + 3 <= size;) {
    const int kind = data[at] % 3;
    const std::size_t length = data[at + 1] | (std::size_t{data[at + 2]} << 8);
    at += 3;
    if (length > size - at) break;
    const std::uint8_t* bytes = data + at;
    at += length;
    if (kind == 0) {
      const auto d = transport::decodeMessage<deepbin::pile_state_t>(bytes, length, world.limits);
      if (!d) continue;
      std::set<int>& ids = items_of_state[{d.message->episode_id, d.message->step_index}];
      for (const auto& item : d.message->items) ids.insert(item.item_id);
      coordinator.onPileState(d.message->worker_id, static_cast<std::uint64_t>(d.message->catalog_hash),
                              transport::fromMessage(*d.message, world.limits));
    } else if (kind == 1) {
      const auto d = transport::decodeMessage<deepbin::grasp_candidates_t>(bytes, length, world.limits);
      if (!d) continue;
      std::vector<agent::PlannedCandidate> planned;
      for (const transport::PlannedGrasp& g : transport::fromMessage(*d.message, world.limits)) {
        planned.push_back({g.grasp, g.grasp_index});
      }
      coordinator.onCandidates(d.message->worker_id, {d.message->episode_id, d.message->step_index}, std::move(planned));
    } else {
      const auto d = transport::decodeMessage<deepbin::step_result_t>(bytes, length, world.limits);
      if (!d) continue;
      coordinator.onStepResult(d.message->worker_id, {d.message->episode_id, d.message->step_index},
                               transport::fromMessage(*d.message, world.limits));
    }
    ++handled;
    now += std::chrono::milliseconds(10);
    (void)coordinator.tick();
  }
  for (const agent::PendingAction& a : sent) {
    const transport::MessageHeader header{1, 0, a.key.first, a.key.second};
    try {
      (void)transport::encodeMessage(transport::toMessage(a.action, header, a.grasp_index), world.limits);
    } catch (const transport::MessageError& error) {
      throw PropertyViolation(policy + ": the agent sent an invalid action: " + error.what());
    }
    if (a.action.kind != GraspAction::Kind::NoCandidate) {
      const auto state = items_of_state.find(a.key);
      require(state != items_of_state.end() && state->second.count(a.action.item_id) == 1,
              policy + ": the agent acted on an item of no state it was sent");
    }
  }
  return handled;
}

/// The input through an agent with the rule that looks items up by id (greedy_highest) and
/// one that draws at random.
inline Outcome checkAgentMessages(const std::uint8_t* data, std::size_t size) {
  const int handled = runAgentOn("greedy_highest", data, size);
  runAgentOn("random", data, size);
  return handled > 0 ? Outcome::Accepted : Outcome::Rejected;
}

}  // namespace deepbin::fuzz
