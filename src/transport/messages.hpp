// The LCM edge: channel names, conversion between the generated deepbin::*_t message types
// and the plain structs of mdp/pile_types.hpp, validation with a reason, and safe decoding.
#pragma once

#include "mdp/crate.hpp"
#include "mdp/pile_types.hpp"

#include <deepbin/grasp_action_t.hpp>
#include <deepbin/grasp_candidates_t.hpp>
#include <deepbin/pile_state_t.hpp>
#include <deepbin/sim_info_t.hpp>
#include <deepbin/step_result_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace deepbin::transport {

inline constexpr const char* kPileStateChannel = "DEEPBIN_PILE_STATE";
inline constexpr const char* kCandidatesChannel = "DEEPBIN_CANDIDATES";
inline constexpr const char* kActionChannel = "DEEPBIN_ACTION";
inline constexpr const char* kStepResultChannel = "DEEPBIN_STEP_RESULT";
/// sim_info_t, published before the first pile state of every episode (what --replay needs).
inline constexpr const char* kSimInfoChannel = "DEEPBIN_SIM_INFO";

// What validation accepts (every field of every message is bounded; utime is not, so that
// old logs still replay). Positions must lie in ValidationLimits::workspace.
inline constexpr int kMaxItems = 64;       // pile_state_t.num_items, step_result_t id lists, sim_info_t.items_per_episode
inline constexpr int kMaxCandidates = 64;  // grasp_candidates_t.num_candidates
inline constexpr int kMaxWorkerId = 1 << 20;              // worker_id: 0 .. this
inline constexpr std::int64_t kMaxEpisodeId = std::int64_t{1} << 48;  // episode_id: 0 .. this
inline constexpr int kMaxStepIndex = 1 << 20;             // step_index: 0 .. this
inline constexpr int kMaxGraspIndex = 1 << 20;            // grasp_candidate_t.grasp_index: -1 .. this
inline constexpr double kQuaternionNormTolerance = 1e-6;
inline constexpr double kDirectionNormTolerance = 1e-6;  // push_direction: unit length, z = 0
inline constexpr double kMaxOpening_m = 1.0;             // grasp_candidate_t.opening_m
inline constexpr double kMaxPushLength_m = 0.5;          // grasp_candidate_t.push_length_m
inline constexpr double kMaxAbsAngle_rad = 4.0 * 3.14159265358979323846;  // grasp_candidate_t.theta_rad
/// step_result_t.reward: at most kMaxRewardPerItem for each of kMaxItems items, in size.
inline constexpr double kMaxAbsStepReward = kMaxItems * kMaxRewardPerItem;
inline constexpr double kMaxStepSimTime_s = 1e4;         // step_result_t.settle_sim_s
inline constexpr double kMaxStepWallTime_s = 1e6;        // step_result_t.step_wall_s
inline constexpr std::size_t kMaxCatalogDirBytes = 4096;  // sim_info_t.catalog_dir

/// A message that failed decoding or validation; what() names the type, field and value.
class MessageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct ValidationLimits {
  int catalog_size = -1;  // item ids must be in [0, catalog_size); < 0: only id >= 0 is checked
  /// Every position (item poses, grasp centres, push starts) must lie in this box [m]. The
  /// default is the largest crate's (mdp/crate.hpp); a process that knows its crate uses
  /// limitsFor() and so rejects anything beyond crateWorkspace() of its [sim.crate].
  Eigen::AlignedBox3d workspace = largestCrateWorkspace();
};

/// The limits of a process with this catalog size and crate.
ValidationLimits limitsFor(int catalog_size, const CrateConfig& crate);

/// Addressing fields every message carries.
struct MessageHeader {
  std::int64_t utime_us = 0;
  int worker_id = 0;
  std::int64_t episode_id = 0;
  int step_index = 0;
};

/// One planned candidate as carried by grasp_candidates_t (kind Grasp or Push).
struct PlannedGrasp {
  GraspAction grasp;
  int grasp_index = -1;  // index into the item's grasp list
};

std::int64_t nowUtime();  // microseconds since the epoch

// Validation: empty string when valid, else the first problem found.
std::string validationError(const deepbin::pile_state_t& msg, const ValidationLimits& limits = {});
std::string validationError(const deepbin::grasp_candidates_t& msg, const ValidationLimits& limits = {});
std::string validationError(const deepbin::grasp_action_t& msg, const ValidationLimits& limits = {});
std::string validationError(const deepbin::step_result_t& msg, const ValidationLimits& limits = {});
std::string validationError(const deepbin::sim_info_t& msg, const ValidationLimits& limits = {});
/// Throws MessageError with validationError(msg, limits) when it is not empty.
template <class Message>
void throwIfInvalid(const Message& msg, const ValidationLimits& limits = {}) {
  std::string reason = validationError(msg, limits);
  if (!reason.empty()) throw MessageError(reason);
}

// Plain struct -> message. Each throws MessageError when the result would be invalid
// (too many items, non-finite numbers, ...), so nothing malformed is ever published.
deepbin::pile_state_t toMessage(const PileState& state, int worker_id, std::uint64_t catalog_hash,
                                std::int64_t utime_us);
deepbin::grasp_action_t toMessage(const GraspAction& action, const MessageHeader& header,
                                  int grasp_index = -1);
deepbin::grasp_candidates_t toMessage(const std::vector<PlannedGrasp>& candidates, const MessageHeader& header);
deepbin::step_result_t toMessage(const StepResult& result, const MessageHeader& header, double step_wall_s);

// Message -> plain struct. Each validates first (throws MessageError).
PileState fromMessage(const deepbin::pile_state_t& msg, const ValidationLimits& limits = {});
GraspAction fromMessage(const deepbin::grasp_action_t& msg, const ValidationLimits& limits = {});
std::vector<PlannedGrasp> fromMessage(const deepbin::grasp_candidates_t& msg, const ValidationLimits& limits = {});
StepResult fromMessage(const deepbin::step_result_t& msg, const ValidationLimits& limits = {});

template <class Message>
MessageHeader headerOf(const Message& msg) {
  return {msg.utime, msg.worker_id, msg.episode_id, msg.step_index};
}

GraspAction::Kind actionKindFromCode(std::int8_t code);  // throws MessageError
std::int8_t actionKindCode(GraspAction::Kind kind);
Termination terminationFromCode(std::int8_t code);       // throws MessageError
std::int8_t terminationCode(Termination termination);

/// A decoded and validated message, or the reason it was rejected.
template <class Message>
struct Decoded {
  std::optional<Message> message;
  std::string error;  // empty when message is set
  explicit operator bool() const { return message.has_value(); }
};

/// Decodes raw bytes (e.g. lcm::ReceiveBuffer data) of one of the five message types and
/// validates the result. Never throws and never allocates from untrusted counts: counts
/// are checked against the limits before the generated decoder sees them.
/// Instantiated for pile_state_t, grasp_candidates_t, grasp_action_t, step_result_t, sim_info_t.
template <class Message>
Decoded<Message> decodeMessage(const void* data, std::size_t size, const ValidationLimits& limits = {});

/// Same, for a buffer an LCM subscription handed over.
template <class Message>
Decoded<Message> decodeMessage(const lcm::ReceiveBuffer& rbuf, const ValidationLimits& limits = {}) {
  return decodeMessage<Message>(rbuf.data, static_cast<std::size_t>(rbuf.data_size), limits);
}

/// Encodes a (valid) message into bytes; throws MessageError when invalid.
template <class Message>
std::vector<std::uint8_t> encodeMessage(const Message& msg, const ValidationLimits& limits = {});

}  // namespace deepbin::transport
