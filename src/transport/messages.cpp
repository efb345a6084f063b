// Conversion, validation and safe decoding of the deepbin LCM messages (see messages.hpp).
#include "transport/messages.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <tuple>

#include <fmt/format.h>

namespace deepbin::transport {
namespace {

bool finite(double v) { return std::isfinite(v); }

/// Empty when `value` is finite and in [lo, hi]; else why not, naming `where`.
std::string checkRange(const std::string& where, double value, double lo, double hi) {
  if (!finite(value)) return fmt::format("{} = {} is not finite", where, value);
  if (value < lo || value > hi) return fmt::format("{} = {} is outside [{}, {}]", where, value, lo, hi);
  return {};
}

/// Empty when (x, y, z) lies in the workspace; else why not, naming the fields and the box.
std::string checkPosition(const std::string& where, double x, double y, double z, const ValidationLimits& limits) {
  for (double v : {x, y, z}) {
    if (!finite(v)) return fmt::format("{} = ({}, {}, {}) is not finite", where, x, y, z);
  }
  const Eigen::AlignedBox3d& box = limits.workspace;
  if (!box.contains(Eigen::Vector3d(x, y, z))) {
    return fmt::format("{} = ({:.6g}, {:.6g}, {:.6g}) m is outside the workspace x, y in [{:.4g}, {:.4g}], z in [{:.4g}, "
                       "{:.4g}] m (the crate's, mdp/crate.hpp)",
                       where, x, y, z, box.min().x(), box.max().x(), box.min().z(), box.max().z());
  }
  return {};
}

std::string checkItemId(const char* where, int id, const ValidationLimits& limits) {
  if (id < 0 || (limits.catalog_size >= 0 && id >= limits.catalog_size)) {
    if (limits.catalog_size >= 0) {
      return fmt::format("{} = {} is out of range for the catalog (0 .. {})", where, id, limits.catalog_size - 1);
    }
    return fmt::format("{} = {} is negative", where, id);
  }
  return {};
}

std::string checkHeader(const char* type, std::int32_t worker_id, std::int64_t episode_id, std::int32_t step_index) {
  if (worker_id < 0) return fmt::format("{}.worker_id = {} is negative", type, worker_id);
  if (worker_id > kMaxWorkerId) return fmt::format("{}.worker_id = {} exceeds the limit {}", type, worker_id, kMaxWorkerId);
  if (episode_id < 0) return fmt::format("{}.episode_id = {} is negative", type, episode_id);
  if (episode_id > kMaxEpisodeId) {
    return fmt::format("{}.episode_id = {} exceeds the limit {}", type, episode_id, kMaxEpisodeId);
  }
  if (step_index < 0) return fmt::format("{}.step_index = {} is negative", type, step_index);
  if (step_index > kMaxStepIndex) {
    return fmt::format("{}.step_index = {} exceeds the limit {}", type, step_index, kMaxStepIndex);
  }
  return {};
}

/// Empty when no id appears twice in `ids` (nor in `others`, when given).
std::string checkDistinct(const std::string& where, const std::vector<std::int32_t>& ids,
                          const std::vector<std::int32_t>* others = nullptr, const char* others_name = "") {
  std::set<std::int32_t> seen;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (!seen.insert(ids[i]).second) return fmt::format("{}[{}] = {} appears twice", where, i, ids[i]);
    if (others != nullptr && std::find(others->begin(), others->end(), ids[i]) != others->end()) {
      return fmt::format("{}[{}] = {} is in {} too", where, i, ids[i], others_name);
    }
  }
  return {};
}

std::string checkCount(const char* type, const char* count_field, std::int64_t count, std::size_t array_size,
                       const char* array_field, int limit) {
  if (count < 0) return fmt::format("{}.{} = {} is negative", type, count_field, count);
  if (count > limit) return fmt::format("{}.{} = {} exceeds the limit {}", type, count_field, count, limit);
  if (static_cast<std::size_t>(count) != array_size) {
    return fmt::format("{}.{} = {} but {} has {} entries", type, count_field, count, array_field, array_size);
  }
  return {};
}

std::string checkCandidate(const std::string& where, const deepbin::grasp_candidate_t& c, const ValidationLimits& limits,
                           bool id_required) {
  if (c.kind != deepbin::grasp_candidate_t::GRASP && c.kind != deepbin::grasp_candidate_t::PUSH) {
    return fmt::format("{}.kind = {} is not a known candidate kind (GRASP 0, PUSH 1)", where, int{c.kind});
  }
  if (id_required) {
    std::string e = checkItemId((where + ".item_id").c_str(), c.item_id, limits);
    if (!e.empty()) return e;
  }
  if (c.grasp_index < -1 || c.grasp_index > kMaxGraspIndex) {
    return fmt::format("{}.grasp_index = {} is outside [-1, {}]", where, c.grasp_index, kMaxGraspIndex);
  }
  const std::pair<const char*, double> fields[] = {
      {"x_m", c.x_m},         {"y_m", c.y_m},         {"theta_rad", c.theta_rad},
      {"depth_m", c.depth_m}, {"p_grasp", c.p_grasp}, {"opening_m", c.opening_m},
      {"push_length_m", c.push_length_m}};
  for (const auto& [name, value] : fields) {
    if (!finite(value)) return fmt::format("{}.{} = {} is not finite", where, name, value);
  }
  std::string e = checkPosition(where + ".(x_m, y_m, depth_m)", c.x_m, c.y_m, c.depth_m, limits);
  if (!e.empty()) return e;
  e = checkRange(where + ".theta_rad", c.theta_rad, -kMaxAbsAngle_rad, kMaxAbsAngle_rad);
  if (!e.empty()) return e;
  if (c.p_grasp < 0.0 || c.p_grasp > 1.0) {
    return fmt::format("{}.p_grasp = {} is outside [0, 1]", where, c.p_grasp);
  }
  double norm_sq = 0.0;
  for (int k = 0; k < 4; ++k) {
    if (!finite(c.orientation[k])) return fmt::format("{}.orientation[{}] = {} is not finite", where, k, c.orientation[k]);
    norm_sq += c.orientation[k] * c.orientation[k];
  }
  if (std::abs(std::sqrt(norm_sq) - 1.0) > kQuaternionNormTolerance) {
    return fmt::format("{}.orientation has norm {:.9g}, not a unit quaternion (tolerance {:g})", where,
                       std::sqrt(norm_sq), kQuaternionNormTolerance);
  }
  if (c.opening_m < 0.0 || c.opening_m > kMaxOpening_m) {
    return fmt::format("{}.opening_m = {} is outside [0, {}]", where, c.opening_m, kMaxOpening_m);
  }
  double dir_sq = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (!finite(c.push_direction[k])) {
      return fmt::format("{}.push_direction[{}] = {} is not finite", where, k, c.push_direction[k]);
    }
    dir_sq += c.push_direction[k] * c.push_direction[k];
  }
  if (c.kind == deepbin::grasp_candidate_t::PUSH) {
    if (std::abs(std::sqrt(dir_sq) - 1.0) > kDirectionNormTolerance || std::abs(c.push_direction[2]) > kDirectionNormTolerance) {
      return fmt::format("{}.push_direction = ({}, {}, {}) is not a horizontal unit vector", where, c.push_direction[0],
                         c.push_direction[1], c.push_direction[2]);
    }
    if (!(c.push_length_m > 0.0) || c.push_length_m > kMaxPushLength_m) {
      return fmt::format("{}.push_length_m = {} is outside (0, {}]", where, c.push_length_m, kMaxPushLength_m);
    }
    if (c.p_grasp != 0.0) return fmt::format("{}.p_grasp = {} must be 0 for a push", where, c.p_grasp);
  } else if (dir_sq != 0.0 || c.push_length_m != 0.0) {
    return fmt::format("{}: a grasp carries push_direction ({}, {}, {}) and push_length_m {}; both must be 0", where,
                       c.push_direction[0], c.push_direction[1], c.push_direction[2], c.push_length_m);
  }
  return {};
}

// Big-endian reads for the pre-decode count check.
bool readInt32(const std::uint8_t* data, std::size_t size, std::size_t offset, std::int32_t& out) {
  if (offset + 4 > size) return false;
  const std::uint32_t v = (std::uint32_t{data[offset]} << 24) | (std::uint32_t{data[offset + 1]} << 16) |
                          (std::uint32_t{data[offset + 2]} << 8) | std::uint32_t{data[offset + 3]};
  out = static_cast<std::int32_t>(v);
  return true;
}

// Byte offsets (after the 8-byte fingerprint) follow the field order in lcmtypes/*.lcm.
constexpr std::size_t kHashBytes = 8;
constexpr std::size_t kCommonHeaderBytes = 8 + 4 + 8 + 4;  // utime, worker_id, episode_id, step_index

std::string checkRawCount(const char* type, const char* field, const std::uint8_t* data, std::size_t size,
                          std::size_t offset, int limit, std::int32_t& count) {
  if (!readInt32(data, size, offset, count)) {
    return fmt::format("{}: truncated message ({} bytes) ends before {}", type, size, field);
  }
  if (count < 0) return fmt::format("{}.{} = {} is negative", type, field, count);
  if (count > limit) return fmt::format("{}.{} = {} exceeds the limit {}", type, field, count, limit);
  return {};
}

// Checks the variable-length counts in the raw bytes before the generated decoder, which
// resizes its vectors to whatever count it reads.
std::string precheckCounts(const deepbin::pile_state_t*, const std::uint8_t* data, std::size_t size) {
  std::int32_t n = 0;
  return checkRawCount("pile_state_t", "num_items", data, size, kHashBytes + kCommonHeaderBytes + 8, kMaxItems, n);
}
std::string precheckCounts(const deepbin::grasp_candidates_t*, const std::uint8_t* data, std::size_t size) {
  std::int32_t n = 0;
  return checkRawCount("grasp_candidates_t", "num_candidates", data, size, kHashBytes + kCommonHeaderBytes,
                       kMaxCandidates, n);
}
std::string precheckCounts(const deepbin::grasp_action_t*, const std::uint8_t*, std::size_t) { return {}; }
std::string precheckCounts(const deepbin::step_result_t*, const std::uint8_t* data, std::size_t size) {
  // action_kind (1), target_item_id (4), grasp_succeeded (1), reward (8)
  const std::size_t removed_offset = kHashBytes + kCommonHeaderBytes + 1 + 4 + 1 + 8;
  std::int32_t num_removed = 0;
  std::string e = checkRawCount("step_result_t", "num_removed", data, size, removed_offset, kMaxItems, num_removed);
  if (!e.empty()) return e;
  std::int32_t num_fell_out = 0;
  return checkRawCount("step_result_t", "num_fell_out", data, size,
                       removed_offset + 4 + 4 * static_cast<std::size_t>(num_removed), kMaxItems, num_fell_out);
}

std::string precheckCounts(const deepbin::sim_info_t*, const std::uint8_t* data, std::size_t size) {
  // base_seed (8), pile_seed (8), items_per_episode (4), catalog_hash (8), then the string's
  // length with its terminating NUL: the generated decoder copies length - 1 bytes.
  const std::size_t length_offset = kHashBytes + kCommonHeaderBytes + 8 + 8 + 4 + 8;
  std::int32_t length = 0;
  std::string e = checkRawCount("sim_info_t", "catalog_dir's length", data, size, length_offset,
                                static_cast<int>(kMaxCatalogDirBytes) + 1, length);
  if (!e.empty()) return e;
  if (length < 1) return "sim_info_t.catalog_dir's length is 0 (an LCM string counts its NUL)";
  // The decoder skips the terminator without looking at it (found by fuzz_sim_info: the
  // message then re-encodes to other bytes): it must be there.
  const std::size_t terminator = length_offset + 4 + static_cast<std::size_t>(length) - 1;
  if (terminator < size && data[terminator] != 0) {
    return fmt::format("sim_info_t.catalog_dir does not end with its NUL (byte 0x{:02x} at offset {})",
                       data[terminator], terminator);
  }
  return {};
}

}  // namespace

ValidationLimits limitsFor(int catalog_size, const CrateConfig& crate) {
  ValidationLimits limits;
  limits.catalog_size = catalog_size;
  limits.workspace = crateWorkspace(crate);
  return limits;
}

std::int64_t nowUtime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

GraspAction::Kind actionKindFromCode(std::int8_t code) {
  switch (code) {
    case deepbin::grasp_action_t::GRASP: return GraspAction::Kind::Grasp;
    case deepbin::grasp_action_t::ORACLE_REMOVE: return GraspAction::Kind::OracleRemove;
    case deepbin::grasp_action_t::NO_CANDIDATE: return GraspAction::Kind::NoCandidate;
    case deepbin::grasp_action_t::PUSH: return GraspAction::Kind::Push;
    default: throw MessageError(fmt::format("unknown action kind {}", int{code}));
  }
}

std::int8_t actionKindCode(GraspAction::Kind kind) {
  switch (kind) {
    case GraspAction::Kind::Grasp: return deepbin::grasp_action_t::GRASP;
    case GraspAction::Kind::OracleRemove: return deepbin::grasp_action_t::ORACLE_REMOVE;
    case GraspAction::Kind::NoCandidate: return deepbin::grasp_action_t::NO_CANDIDATE;
    case GraspAction::Kind::Push: return deepbin::grasp_action_t::PUSH;
  }
  throw MessageError(fmt::format("unknown GraspAction::Kind {}", static_cast<int>(kind)));
}

Termination terminationFromCode(std::int8_t code) {
  switch (code) {
    case deepbin::step_result_t::NOT_DONE: return Termination::NotDone;
    case deepbin::step_result_t::CRATE_EMPTY: return Termination::CrateEmpty;
    case deepbin::step_result_t::NO_CANDIDATE: return Termination::NoCandidate;
    case deepbin::step_result_t::NO_REMOVAL_STREAK: return Termination::NoRemovalStreak;
    case deepbin::step_result_t::PHYSICS_FAILURE: return Termination::PhysicsFailure;
    case deepbin::step_result_t::STEP_LIMIT: return Termination::StepLimit;
    default: throw MessageError(fmt::format("unknown termination code {}", int{code}));
  }
}

std::int8_t terminationCode(Termination termination) {
  switch (termination) {
    case Termination::NotDone: return deepbin::step_result_t::NOT_DONE;
    case Termination::CrateEmpty: return deepbin::step_result_t::CRATE_EMPTY;
    case Termination::NoCandidate: return deepbin::step_result_t::NO_CANDIDATE;
    case Termination::NoRemovalStreak: return deepbin::step_result_t::NO_REMOVAL_STREAK;
    case Termination::PhysicsFailure: return deepbin::step_result_t::PHYSICS_FAILURE;
    case Termination::StepLimit: return deepbin::step_result_t::STEP_LIMIT;
  }
  throw MessageError(fmt::format("unknown Termination {}", static_cast<int>(termination)));
}

// ---------------------------------------------------------------------------------------
// Validation

std::string validationError(const deepbin::pile_state_t& msg, const ValidationLimits& limits) {
  std::string e = checkHeader("pile_state_t", msg.worker_id, msg.episode_id, msg.step_index);
  if (!e.empty()) return e;
  e = checkCount("pile_state_t", "num_items", msg.num_items, msg.items.size(), "items", kMaxItems);
  if (!e.empty()) return e;
  std::set<int> seen_ids;
  for (std::size_t i = 0; i < msg.items.size(); ++i) {
    const deepbin::item_pose_t& item = msg.items[i];
    const std::string where = fmt::format("pile_state_t.items[{}]", i);
    e = checkItemId((where + ".item_id").c_str(), item.item_id, limits);
    if (!e.empty()) return e;
    if (!seen_ids.insert(item.item_id).second) {
      return fmt::format("{}.item_id = {} appears twice in the pile", where, item.item_id);
    }
    e = checkPosition(where + ".position_m", item.position_m[0], item.position_m[1], item.position_m[2], limits);
    if (!e.empty()) return e;
    double norm_sq = 0.0;
    for (int k = 0; k < 4; ++k) {
      if (!finite(item.orientation_wxyz[k])) {
        return fmt::format("{}.orientation_wxyz[{}] = {} is not finite", where, k, item.orientation_wxyz[k]);
      }
      norm_sq += item.orientation_wxyz[k] * item.orientation_wxyz[k];
    }
    const double norm = std::sqrt(norm_sq);
    if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
      return fmt::format("{}.orientation_wxyz has norm {:.9g}, not a unit quaternion (tolerance {:g})", where, norm,
                         kQuaternionNormTolerance);
    }
  }
  return {};
}

std::string validationError(const deepbin::grasp_candidates_t& msg, const ValidationLimits& limits) {
  std::string e = checkHeader("grasp_candidates_t", msg.worker_id, msg.episode_id, msg.step_index);
  if (!e.empty()) return e;
  e = checkCount("grasp_candidates_t", "num_candidates", msg.num_candidates, msg.candidates.size(), "candidates",
                 kMaxCandidates);
  if (!e.empty()) return e;
  for (std::size_t i = 0; i < msg.candidates.size(); ++i) {
    e = checkCandidate(fmt::format("grasp_candidates_t.candidates[{}]", i), msg.candidates[i], limits, true);
    if (!e.empty()) return e;
  }
  return {};
}

std::string validationError(const deepbin::grasp_action_t& msg, const ValidationLimits& limits) {
  std::string e = checkHeader("grasp_action_t", msg.worker_id, msg.episode_id, msg.step_index);
  if (!e.empty()) return e;
  if (msg.kind != deepbin::grasp_action_t::GRASP && msg.kind != deepbin::grasp_action_t::ORACLE_REMOVE &&
      msg.kind != deepbin::grasp_action_t::NO_CANDIDATE && msg.kind != deepbin::grasp_action_t::PUSH) {
    return fmt::format(
        "grasp_action_t.kind = {} is not a known action kind (GRASP 0, ORACLE_REMOVE 1, NO_CANDIDATE 2, PUSH 3)",
        int{msg.kind});
  }
  const bool is_push = msg.kind == deepbin::grasp_action_t::PUSH;
  if (is_push != (msg.grasp.kind == deepbin::grasp_candidate_t::PUSH)) {
    return fmt::format("grasp_action_t.kind = {} does not match grasp.kind = {}", int{msg.kind}, int{msg.grasp.kind});
  }
  const bool names_item = msg.kind != deepbin::grasp_action_t::NO_CANDIDATE;
  return checkCandidate("grasp_action_t.grasp", msg.grasp, limits, names_item);
}

std::string validationError(const deepbin::step_result_t& msg, const ValidationLimits& limits) {
  std::string e = checkHeader("step_result_t", msg.worker_id, msg.episode_id, msg.step_index);
  if (!e.empty()) return e;
  if (msg.action_kind < 0 || msg.action_kind > deepbin::grasp_action_t::PUSH) {
    return fmt::format("step_result_t.action_kind = {} is not a known action kind", int{msg.action_kind});
  }
  if (msg.action_kind != deepbin::grasp_action_t::NO_CANDIDATE) {
    e = checkItemId("step_result_t.target_item_id", msg.target_item_id, limits);
    if (!e.empty()) return e;
  }
  e = checkCount("step_result_t", "num_removed", msg.num_removed, msg.removed_ids.size(), "removed_ids", kMaxItems);
  if (!e.empty()) return e;
  e = checkCount("step_result_t", "num_fell_out", msg.num_fell_out, msg.fell_out_ids.size(), "fell_out_ids", kMaxItems);
  if (!e.empty()) return e;
  for (std::size_t i = 0; i < msg.removed_ids.size(); ++i) {
    e = checkItemId(fmt::format("step_result_t.removed_ids[{}]", i).c_str(), msg.removed_ids[i], limits);
    if (!e.empty()) return e;
  }
  for (std::size_t i = 0; i < msg.fell_out_ids.size(); ++i) {
    e = checkItemId(fmt::format("step_result_t.fell_out_ids[{}]", i).c_str(), msg.fell_out_ids[i], limits);
    if (!e.empty()) return e;
  }
  if (msg.termination < deepbin::step_result_t::NOT_DONE || msg.termination > deepbin::step_result_t::STEP_LIMIT) {
    return fmt::format("step_result_t.termination = {} is not a known termination", int{msg.termination});
  }
  if (msg.episode_done != (msg.termination != deepbin::step_result_t::NOT_DONE)) {
    return fmt::format("step_result_t.episode_done = {} contradicts termination = {}", msg.episode_done,
                       int{msg.termination});
  }
  e = checkDistinct("step_result_t.removed_ids", msg.removed_ids, &msg.fell_out_ids, "fell_out_ids");
  if (!e.empty()) return e;
  e = checkDistinct("step_result_t.fell_out_ids", msg.fell_out_ids);
  if (!e.empty()) return e;
  const double workspace_diagonal_m = limits.workspace.diagonal().norm();
  const std::tuple<const char*, double, double, double> fields[] = {
      {"reward", msg.reward, -kMaxAbsStepReward, kMaxAbsStepReward},
      {"settle_sim_s", msg.settle_sim_s, 0.0, kMaxStepSimTime_s},
      {"max_penetration_m", msg.max_penetration_m, 0.0, workspace_diagonal_m},
      {"step_wall_s", msg.step_wall_s, 0.0, kMaxStepWallTime_s}};
  for (const auto& [name, value, lo, hi] : fields) {
    e = checkRange(fmt::format("step_result_t.{}", name), value, lo, hi);
    if (!e.empty()) return e;
  }
  return {};
}

std::string validationError(const deepbin::sim_info_t& msg, const ValidationLimits&) {
  std::string e = checkHeader("sim_info_t", msg.worker_id, msg.episode_id, msg.step_index);
  if (!e.empty()) return e;
  if (msg.step_index != 0) return fmt::format("sim_info_t.step_index = {} must be 0 (an episode's start)", msg.step_index);
  if (msg.items_per_episode < 1 || msg.items_per_episode > kMaxItems) {
    return fmt::format("sim_info_t.items_per_episode = {} is outside [1, {}]", msg.items_per_episode, kMaxItems);
  }
  if (msg.catalog_dir.size() > kMaxCatalogDirBytes) {
    return fmt::format("sim_info_t.catalog_dir is {} bytes long, over the limit {}", msg.catalog_dir.size(),
                       kMaxCatalogDirBytes);
  }
  for (std::size_t i = 0; i < msg.catalog_dir.size(); ++i) {
    const auto byte = static_cast<unsigned char>(msg.catalog_dir[i]);
    if (byte < 0x20 || byte == 0x7f) {
      return fmt::format("sim_info_t.catalog_dir has a control byte 0x{:02x} at offset {} (not a path)", byte, i);
    }
  }
  return {};
}

// ---------------------------------------------------------------------------------------
// Conversion

deepbin::pile_state_t toMessage(const PileState& state, int worker_id, std::uint64_t catalog_hash,
                                std::int64_t utime_us) {
  deepbin::pile_state_t msg;
  msg.utime = utime_us;
  msg.worker_id = worker_id;
  msg.episode_id = state.episode_id;
  msg.step_index = state.step_index;
  msg.catalog_hash = static_cast<std::int64_t>(catalog_hash);
  msg.num_items = static_cast<std::int32_t>(state.items.size());
  msg.items.resize(state.items.size());
  for (std::size_t i = 0; i < state.items.size(); ++i) {
    const ItemPose& pose = state.items[i];
    deepbin::item_pose_t& out = msg.items[i];
    out.item_id = pose.item_id;
    for (int k = 0; k < 3; ++k) out.position_m[k] = pose.position_m[k];
    out.orientation_wxyz[0] = pose.orientation.w();
    out.orientation_wxyz[1] = pose.orientation.x();
    out.orientation_wxyz[2] = pose.orientation.y();
    out.orientation_wxyz[3] = pose.orientation.z();
  }
  throwIfInvalid(msg);
  return msg;
}

namespace {
deepbin::grasp_candidate_t candidateOf(const GraspAction& action, int grasp_index) {
  deepbin::grasp_candidate_t c;
  const bool push = action.kind == GraspAction::Kind::Push;
  c.kind = push ? deepbin::grasp_candidate_t::PUSH : deepbin::grasp_candidate_t::GRASP;
  c.item_id = action.item_id;
  c.grasp_index = grasp_index;
  c.x_m = action.x_m;
  c.y_m = action.y_m;
  c.theta_rad = action.theta_rad;
  c.depth_m = action.depth_m;
  c.p_grasp = action.p_grasp;
  c.orientation[0] = action.gripper_orientation.w();
  c.orientation[1] = action.gripper_orientation.x();
  c.orientation[2] = action.gripper_orientation.y();
  c.orientation[3] = action.gripper_orientation.z();
  c.opening_m = action.opening_m;
  for (int k = 0; k < 3; ++k) c.push_direction[k] = push ? action.push_direction[k] : 0.0;
  c.push_length_m = push ? action.push_length_m : 0.0;
  return c;
}
GraspAction actionOf(const deepbin::grasp_candidate_t& c, GraspAction::Kind kind) {
  GraspAction action;
  action.kind = kind;
  action.item_id = c.item_id;
  action.x_m = c.x_m;
  action.y_m = c.y_m;
  action.theta_rad = c.theta_rad;
  action.depth_m = c.depth_m;
  action.p_grasp = c.p_grasp;
  action.gripper_orientation = Eigen::Quaterniond(c.orientation[0], c.orientation[1], c.orientation[2], c.orientation[3]);
  action.opening_m = c.opening_m;
  if (kind == GraspAction::Kind::Push) {
    action.push_direction = Eigen::Vector3d(c.push_direction[0], c.push_direction[1], c.push_direction[2]);
    action.push_length_m = c.push_length_m;
  }
  return action;
}
}  // namespace

deepbin::grasp_action_t toMessage(const GraspAction& action, const MessageHeader& header, int grasp_index) {
  deepbin::grasp_action_t msg;
  msg.utime = header.utime_us;
  msg.worker_id = header.worker_id;
  msg.episode_id = header.episode_id;
  msg.step_index = header.step_index;
  msg.kind = actionKindCode(action.kind);
  msg.grasp = candidateOf(action, grasp_index);
  throwIfInvalid(msg);
  return msg;
}

deepbin::grasp_candidates_t toMessage(const std::vector<PlannedGrasp>& candidates, const MessageHeader& header) {
  deepbin::grasp_candidates_t msg;
  msg.utime = header.utime_us;
  msg.worker_id = header.worker_id;
  msg.episode_id = header.episode_id;
  msg.step_index = header.step_index;
  msg.num_candidates = static_cast<std::int32_t>(candidates.size());
  for (const PlannedGrasp& c : candidates) msg.candidates.push_back(candidateOf(c.grasp, c.grasp_index));
  throwIfInvalid(msg);
  return msg;
}

deepbin::step_result_t toMessage(const StepResult& result, const MessageHeader& header, double step_wall_s) {
  deepbin::step_result_t msg;
  msg.utime = header.utime_us;
  msg.worker_id = header.worker_id;
  msg.episode_id = header.episode_id;
  msg.step_index = header.step_index;
  msg.action_kind = actionKindCode(result.action_kind);
  msg.target_item_id = result.target_item_id;
  msg.grasp_succeeded = result.grasp_succeeded;
  msg.reward = result.reward;
  msg.num_removed = static_cast<std::int32_t>(result.removed_ids.size());
  msg.removed_ids.assign(result.removed_ids.begin(), result.removed_ids.end());
  msg.num_fell_out = static_cast<std::int32_t>(result.fell_out_ids.size());
  msg.fell_out_ids.assign(result.fell_out_ids.begin(), result.fell_out_ids.end());
  msg.episode_done = result.done;
  msg.termination = terminationCode(result.termination);
  msg.settle_sim_s = result.settle.sim_s;
  msg.settle_cap_hit = result.settle.hit_cap;
  msg.max_penetration_m = result.settle.max_penetration_m;
  msg.step_wall_s = step_wall_s;
  throwIfInvalid(msg);
  return msg;
}

PileState fromMessage(const deepbin::pile_state_t& msg, const ValidationLimits& limits) {
  throwIfInvalid(msg, limits);
  PileState state;
  state.episode_id = msg.episode_id;
  state.step_index = msg.step_index;
  state.items.reserve(msg.items.size());
  for (const deepbin::item_pose_t& item : msg.items) {
    ItemPose pose;
    pose.item_id = item.item_id;
    pose.position_m = Eigen::Vector3d(item.position_m[0], item.position_m[1], item.position_m[2]);
    pose.orientation = Eigen::Quaterniond(item.orientation_wxyz[0], item.orientation_wxyz[1], item.orientation_wxyz[2],
                                          item.orientation_wxyz[3]);
    state.items.push_back(pose);
  }
  return state;
}

GraspAction fromMessage(const deepbin::grasp_action_t& msg, const ValidationLimits& limits) {
  throwIfInvalid(msg, limits);
  return actionOf(msg.grasp, actionKindFromCode(msg.kind));
}

std::vector<PlannedGrasp> fromMessage(const deepbin::grasp_candidates_t& msg, const ValidationLimits& limits) {
  throwIfInvalid(msg, limits);
  std::vector<PlannedGrasp> out;
  for (const deepbin::grasp_candidate_t& c : msg.candidates) {
    out.push_back({actionOf(c, c.kind == deepbin::grasp_candidate_t::PUSH ? GraspAction::Kind::Push : GraspAction::Kind::Grasp), c.grasp_index});
  }
  return out;
}

StepResult fromMessage(const deepbin::step_result_t& msg, const ValidationLimits& limits) {
  throwIfInvalid(msg, limits);
  StepResult result;
  result.action_kind = actionKindFromCode(msg.action_kind);
  result.target_item_id = msg.target_item_id;
  result.grasp_succeeded = msg.grasp_succeeded;
  result.reward = msg.reward;
  result.removed_ids.assign(msg.removed_ids.begin(), msg.removed_ids.end());
  result.fell_out_ids.assign(msg.fell_out_ids.begin(), msg.fell_out_ids.end());
  result.done = msg.episode_done;
  result.termination = terminationFromCode(msg.termination);
  result.settle.sim_s = msg.settle_sim_s;
  result.settle.hit_cap = msg.settle_cap_hit;
  result.settle.max_penetration_m = msg.max_penetration_m;
  return result;
}

// ---------------------------------------------------------------------------------------
// Bytes

template <class Message>
Decoded<Message> decodeMessage(const void* data, std::size_t size, const ValidationLimits& limits) {
  Decoded<Message> out;
  const char* type = Message::getTypeName();
  if (data == nullptr && size > 0) {
    out.error = fmt::format("{}: null buffer of {} bytes", type, size);
    return out;
  }
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  if (size < kHashBytes || size > static_cast<std::size_t>(1 << 30)) {
    out.error = fmt::format("{}: message of {} bytes cannot hold this type", type, size);
    return out;
  }
  std::uint64_t fingerprint = 0;
  for (std::size_t i = 0; i < kHashBytes; ++i) fingerprint = (fingerprint << 8) | bytes[i];
  if (static_cast<std::int64_t>(fingerprint) != Message::getHash()) {
    out.error = fmt::format("{}: fingerprint 0x{:016x} is not this type's 0x{:016x} (wrong type or garbage)", type,
                            fingerprint, static_cast<std::uint64_t>(Message::getHash()));
    return out;
  }
  std::string e = precheckCounts(static_cast<const Message*>(nullptr), bytes, size);
  if (!e.empty()) {
    out.error = e;
    return out;
  }
  Message msg;
  int used = -1;
  try {
    used = msg.decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& ex) {  // e.g. allocation failure; never propagate
    out.error = fmt::format("{}: decoding threw: {}", type, ex.what());
    return out;
  }
  if (used < 0) {
    out.error = fmt::format("{}: decode failed on {} bytes (truncated or corrupt)", type, size);
    return out;
  }
  if (static_cast<std::size_t>(used) != size) {
    out.error = fmt::format("{}: {} trailing bytes after the {}-byte message", type, size - used, used);
    return out;
  }
  e = validationError(msg, limits);
  if (!e.empty()) {
    out.error = e;
    return out;
  }
  out.message = std::move(msg);
  return out;
}

template <class Message>
std::vector<std::uint8_t> encodeMessage(const Message& msg, const ValidationLimits& limits) {
  throwIfInvalid(msg, limits);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  const int written = msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  if (written != static_cast<int>(bytes.size())) {
    throw MessageError(fmt::format("{}: encode wrote {} of {} bytes", Message::getTypeName(), written, bytes.size()));
  }
  return bytes;
}

template Decoded<deepbin::pile_state_t> decodeMessage(const void*, std::size_t, const ValidationLimits&);
template Decoded<deepbin::grasp_candidates_t> decodeMessage(const void*, std::size_t, const ValidationLimits&);
template Decoded<deepbin::grasp_action_t> decodeMessage(const void*, std::size_t, const ValidationLimits&);
template Decoded<deepbin::step_result_t> decodeMessage(const void*, std::size_t, const ValidationLimits&);
template Decoded<deepbin::sim_info_t> decodeMessage(const void*, std::size_t, const ValidationLimits&);
template std::vector<std::uint8_t> encodeMessage(const deepbin::pile_state_t&, const ValidationLimits&);
template std::vector<std::uint8_t> encodeMessage(const deepbin::grasp_candidates_t&, const ValidationLimits&);
template std::vector<std::uint8_t> encodeMessage(const deepbin::grasp_action_t&, const ValidationLimits&);
template std::vector<std::uint8_t> encodeMessage(const deepbin::step_result_t&, const ValidationLimits&);
template std::vector<std::uint8_t> encodeMessage(const deepbin::sim_info_t&, const ValidationLimits&);

}  // namespace deepbin::transport
