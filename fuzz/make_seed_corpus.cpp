// Writes the seed corpus: a few valid encoded messages per type, small OBJ/STL/PLY meshes,
// URDFs and config files, and inputs the consumers act on (a pile state of the fuzz world's
// catalog, actions on its small pile, message sequences for the agent), as
// fuzz/corpus/<target>/seed_*; and the regressions written by hand (regressions/hand_*), such
// as the pile state with an item at x = 1e250 m that crashed the planner in FCL.
// Usage: fuzz_make_seed_corpus DIR
#include "fuzz/fuzz_targets.hpp"

#include <iostream>
#include <sstream>

namespace fs = std::filesystem;
using namespace deepbin;

namespace {

void save(const fs::path& dir, const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir / target);
  const fs::path file = dir / target / ("seed_" + name);
  fuzz::writeFile(file, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  const fuzz::Outcome outcome = fuzz::targetNamed(target).check(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                                                bytes.size());
  std::cout << file.string() << ": " << (outcome == fuzz::Outcome::Accepted ? "accepted" : "rejected") << "\n";
}
template <class Message>
void saveMessage(const fs::path& dir, const std::string& target, const std::string& name, const Message& msg) {
  const std::vector<std::uint8_t> bytes = transport::encodeMessage(msg);
  save(dir, target, name, std::string(bytes.begin(), bytes.end()));
}

PileState pile(int items) {
  PileState state;
  state.episode_id = 3;
  state.step_index = 2;
  for (int i = 0; i < items; ++i) {
    ItemPose pose;
    pose.item_id = (i * 7) % 32;
    pose.position_m = Eigen::Vector3d(0.01 * i - 0.03, 0.02 - 0.005 * i, 0.01 + 0.012 * i);
    pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(1, i, 2).normalized()));
    state.items.push_back(pose);
  }
  return state;
}

/// A saved input that must stay handled (fuzz/corpus/<target>/regressions/hand_<name>).
void saveRegression(const fs::path& dir, const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir / target / "regressions");
  const fs::path file = dir / target / "regressions" / ("hand_" + name);
  fuzz::writeFile(file, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  const fuzz::Outcome outcome = fuzz::targetNamed(target).check(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                                                bytes.size());
  std::cout << file.string() << ": " << (outcome == fuzz::Outcome::Accepted ? "accepted" : "rejected") << "\n";
}

template <class Message>
std::string rawBytes(const Message& msg) {  // encoded without validation (for regressions)
  std::string bytes(static_cast<std::size_t>(msg.getEncodedSize()), '\0');
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}
template <class Message>
std::string validBytes(const Message& msg) {
  const std::vector<std::uint8_t> bytes = transport::encodeMessage(msg);
  return std::string(bytes.begin(), bytes.end());
}

/// The oracle's removal of item 4 and the action that ends an episode, for `target`.
void saveOracleAndNoCandidate(const fs::path& dir, const std::string& target, const transport::MessageHeader& header) {
  GraspAction oracle;
  oracle.kind = GraspAction::Kind::OracleRemove;
  oracle.item_id = 4;
  saveMessage(dir, target, "oracle", transport::toMessage(oracle, header));
  GraspAction none;
  none.kind = GraspAction::Kind::NoCandidate;
  saveMessage(dir, target, "no_candidate", transport::toMessage(none, header));
}

void simInfoSeeds(const fs::path& dir) {
  deepbin::sim_info_t info;
  info.utime = 1700000000000000;
  info.worker_id = 1;
  info.episode_id = 4;
  info.step_index = 0;
  info.base_seed = 7;
  info.pile_seed = static_cast<std::int64_t>(0x9e3779b97f4a7c15ULL);
  info.items_per_episode = 10;
  info.catalog_hash = 0x1234;
  info.catalog_dir = "";
  saveMessage(dir, "sim_info", "builtin", info);
  info.catalog_dir = "../shared/meshes/random_objects";
  saveMessage(dir, "sim_info", "catalog_dir", info);
}

/// The pile state with an item at x = 1e250 m (finite, accepted before bounds existed): it
/// crashed deepbin_planner in FCL's AABB tree (issue #27). Rejected now, naming the field.
deepbin::pile_state_t farAwayState(std::uint64_t catalog_hash) {
  deepbin::pile_state_t msg = transport::toMessage(fuzz::smallPile(), 0, catalog_hash, 1);
  msg.items[1].position_m[0] = 1e250;
  return msg;
}

void plannerSeeds(const fs::path& dir) {
  const std::uint64_t hash = fuzz::consumerWorld().catalog.hash();
  saveMessage(dir, "planner_state", "small_pile", transport::toMessage(fuzz::smallPile(), 0, hash, 1));
  PileState stacked = fuzz::smallPile(2);
  stacked.step_index = 3;
  stacked.items[1].position_m = stacked.items[0].position_m + Eigen::Vector3d(0.005, 0.0, 0.03);
  stacked.items.push_back(ItemPose{5, Eigen::Vector3d(0.03, -0.04, 0.02),
                                   Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()))});
  saveMessage(dir, "planner_state", "stacked", transport::toMessage(stacked, 1, hash, 2));
  saveRegression(dir, "planner_state", "item_at_1e250_m", rawBytes(farAwayState(hash)));
  saveRegression(dir, "pile_state", "item_at_1e250_m", rawBytes(farAwayState(hash)));
}

void simActionSeeds(const fs::path& dir, const transport::MessageHeader& header) {
  const PileState pile = fuzz::smallPile();
  GraspAction grasp;
  grasp.item_id = 2;
  grasp.x_m = pile.items[1].position_m.x();
  grasp.y_m = pile.items[1].position_m.y();
  grasp.depth_m = pile.items[1].position_m.z();
  grasp.p_grasp = 0.9;
  grasp.opening_m = 0.03;
  saveMessage(dir, "sim_action", "grasp", transport::toMessage(grasp, header, 0));
  GraspAction unlikely = grasp;
  unlikely.item_id = 4;
  unlikely.p_grasp = 0.0;
  saveMessage(dir, "sim_action", "failed_grasp", transport::toMessage(unlikely, header, 1));
  GraspAction push;
  push.kind = GraspAction::Kind::Push;
  push.item_id = 0;
  push.x_m = pile.items[0].position_m.x() - 0.04;
  push.y_m = pile.items[0].position_m.y();
  push.depth_m = 0.01;
  push.push_direction = Eigen::Vector3d::UnitX();
  push.push_length_m = 0.05;
  saveMessage(dir, "sim_action", "push", transport::toMessage(push, header));
  saveOracleAndNoCandidate(dir, "sim_action", header);
  deepbin::grasp_action_t far_msg = transport::toMessage(push, header);
  far_msg.grasp.x_m = 1e250;
  saveRegression(dir, "sim_action", "push_from_1e250_m", rawBytes(far_msg));
}

/// An episode the agent plays on the small pile: the candidates of the first state, the
/// result of its grasp, the next state, its candidates and a final result; plus the same with
/// stale, foreign and duplicated copies mixed in.
void agentSeeds(const fs::path& dir) {
  const std::uint64_t hash = fuzz::consumerWorld().catalog.hash();
  const PileState first = fuzz::smallPile();
  auto candidatesFor = [](const PileState& state, int step) {
    std::vector<transport::PlannedGrasp> planned;
    for (std::size_t i = 0; i < state.items.size(); ++i) {
      GraspAction g;
      g.item_id = state.items[i].item_id;
      g.x_m = state.items[i].position_m.x();
      g.y_m = state.items[i].position_m.y();
      g.depth_m = state.items[i].position_m.z();
      g.p_grasp = 0.5 + 0.1 * static_cast<double>(i);
      g.opening_m = 0.03;
      planned.push_back({g, static_cast<int>(i)});
    }
    return validBytes(transport::toMessage(planned, {2, 0, state.episode_id, step}));
  };
  auto resultFor = [](int step, int removed, bool done) {
    StepResult r;
    r.target_item_id = removed;
    r.grasp_succeeded = true;
    r.removed_ids = {removed};
    r.reward = 1.0;
    r.done = done;
    r.termination = done ? Termination::CrateEmpty : Termination::NotDone;
    return validBytes(transport::toMessage(r, {3, 0, 0, step}, 0.01));
  };
  auto bytesOf = [](const std::string& s) { return std::vector<std::uint8_t>(s.begin(), s.end()); };
  PileState second = first;
  second.step_index = 1;
  second.items.erase(second.items.begin() + 2);
  const std::string episode = fuzz::agentFrame(1, bytesOf(candidatesFor(first, 0))) +
                              fuzz::agentFrame(2, bytesOf(resultFor(0, 4, false))) +
                              fuzz::agentFrame(0, bytesOf(validBytes(transport::toMessage(second, 0, hash, 4)))) +
                              fuzz::agentFrame(1, bytesOf(candidatesFor(second, 1))) +
                              fuzz::agentFrame(2, bytesOf(resultFor(1, 2, true)));
  save(dir, "agent_messages", "episode", episode);
  PileState foreign = first;
  foreign.episode_id = 9;
  const std::string noisy = fuzz::agentFrame(2, bytesOf(resultFor(5, 4, false))) +
                            fuzz::agentFrame(0, bytesOf(validBytes(transport::toMessage(foreign, 3, hash, 4)))) +
                            fuzz::agentFrame(1, bytesOf(candidatesFor(first, 0))) +
                            fuzz::agentFrame(1, bytesOf(candidatesFor(first, 0))) +
                            fuzz::agentFrame(0, bytesOf(validBytes(transport::toMessage(first, 0, hash ^ 1, 4)))) +
                            fuzz::agentFrame(2, bytesOf(resultFor(0, 4, false)));
  save(dir, "agent_messages", "noisy", noisy);
}

/// Valid pile states, candidates and actions.
void messageSeeds(const fs::path& dir, const transport::MessageHeader& header) {
  saveMessage(dir, "pile_state", "empty", transport::toMessage(pile(0), 0, 42, 1));
  saveMessage(dir, "pile_state", "three_items", transport::toMessage(pile(3), 1, 0x1234567890abcdefULL, 2));
  saveMessage(dir, "pile_state", "ten_items", transport::toMessage(pile(10), 2, 7, 3));

  std::vector<transport::PlannedGrasp> candidates(3);
  for (int i = 0; i < 3; ++i) {
    candidates[i].grasp.item_id = 2 * i;
    candidates[i].grasp.x_m = 0.01 * i;
    candidates[i].grasp.theta_rad = 0.4 * i;
    candidates[i].grasp.depth_m = 0.02;
    candidates[i].grasp.p_grasp = 0.3 + 0.2 * i;
    candidates[i].grasp_index = 5 * i;
  }
  saveMessage(dir, "grasp_candidates", "none", transport::toMessage(std::vector<transport::PlannedGrasp>{}, header));
  saveMessage(dir, "grasp_candidates", "three", transport::toMessage(candidates, header));

  // A grasp approached 0.5 rad off vertical (jaw axis along y, leaning towards +x) and a push
  // of the closed gripper 8 cm along a horizontal direction.
  GraspAction tilted;
  tilted.item_id = 6;
  tilted.x_m = 0.015;
  tilted.y_m = -0.01;
  tilted.theta_rad = 1.5707963267948966;
  tilted.depth_m = 0.03;
  tilted.p_grasp = 0.55;
  tilted.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()) *
                                                  Eigen::AngleAxisd(tilted.theta_rad, Eigen::Vector3d::UnitZ()));
  tilted.opening_m = 0.028;
  GraspAction push;
  push.kind = GraspAction::Kind::Push;
  push.item_id = 4;
  push.x_m = -0.05;
  push.y_m = 0.02;
  push.theta_rad = 0.3;
  push.depth_m = 0.012;
  push.gripper_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(push.theta_rad, Eigen::Vector3d::UnitZ()));
  push.push_direction = Eigen::Vector3d(0.8, -0.6, 0.0);
  push.push_length_m = 0.08;
  std::vector<transport::PlannedGrasp> mixed = candidates;
  mixed.push_back({tilted, 9});
  mixed.push_back({push, -1});
  saveMessage(dir, "grasp_candidates", "tilted_and_push", transport::toMessage(mixed, header));

  GraspAction grasp = candidates[1].grasp;
  saveMessage(dir, "grasp_action", "grasp", transport::toMessage(grasp, header, 5));
  saveMessage(dir, "grasp_action", "tilted_grasp", transport::toMessage(tilted, header, 9));
  saveMessage(dir, "grasp_action", "push", transport::toMessage(push, header));
  saveOracleAndNoCandidate(dir, "grasp_action", header);

}

/// Valid step results: items fallen out, the crate emptied, a failed grasp, a push.
void resultSeeds(const fs::path& dir, const transport::MessageHeader& header) {
  StepResult result;
  result.target_item_id = 4;
  result.grasp_succeeded = true;
  result.removed_ids = {4};
  result.fell_out_ids = {9, 2};
  result.reward = -19.0;
  result.settle.sim_s = 0.4;
  saveMessage(dir, "step_result", "fell_out", transport::toMessage(result, header, 0.01));
  StepResult last;
  last.target_item_id = 1;
  last.removed_ids = {1};
  last.grasp_succeeded = true;
  last.reward = 1.0;
  last.done = true;
  last.termination = Termination::CrateEmpty;
  saveMessage(dir, "step_result", "crate_empty", transport::toMessage(last, header, 0.02));
  StepResult failed;
  failed.target_item_id = 3;
  saveMessage(dir, "step_result", "failed", transport::toMessage(failed, header, 0.0));
  StepResult pushed;
  pushed.action_kind = GraspAction::Kind::Push;
  pushed.target_item_id = 4;
  pushed.settle.sim_s = 0.9;
  saveMessage(dir, "step_result", "push", transport::toMessage(pushed, header, 0.03));

}

/// Small OBJ, STL and PLY meshes.
void meshSeeds(const fs::path& dir) {
  const std::string cube = fuzz::cubeObj();
  save(dir, "mesh_obj", "cube.obj", cube);
  save(dir, "mesh_obj", "two_parts.obj",
       "o a\nv 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nv 0 0 0.01\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
       "o b\nv 0.02 0 0\nv 0.03 0 0\nv 0.02 0.01 0\nv 0.02 0 0.01\nf 5 7 6\nf 5 6 8\nf 5 8 7\nf 6 7 8\n");
  save(dir, "mesh_obj", "quads.obj",
       "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
       "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  const char* tetra_stl =
      "solid t\n"
      "facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
      "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
      "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\n"
      "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
      "endsolid t\n";
  save(dir, "mesh_stl", "tetra_ascii.stl", tetra_stl);
  {  // the same tetrahedron as binary STL: 80-byte header, count, 50 bytes per triangle
    std::string bytes(80, ' ');
    const float tris[4][12] = {{0, 0, -1, 0, 0, 0, 0, 1, 0, 1, 0, 0},
                               {0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1},
                               {-1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0},
                               {1, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1}};
    const std::uint32_t count = 4;
    bytes.append(reinterpret_cast<const char*>(&count), 4);
    for (const auto& t : tris) {
      bytes.append(reinterpret_cast<const char*>(t), sizeof(t));
      bytes.append(2, '\0');
    }
    save(dir, "mesh_stl", "tetra_binary.stl", bytes);
  }
  save(dir, "mesh_ply", "tetra_ascii.ply",
       "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  save(dir, "mesh_ply", "square_quads.ply",
       "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 6\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
       "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n");

}

/// URDFs beside a cube mesh, and config files.
void urdfAndConfigSeeds(const fs::path& dir) {
  save(dir, "urdf", "full.urdf",
       "<?xml version='1.0'?>\n<robot name='cube'><link name='base'>\n"
       "<contact><lateral_friction value='0.7'/></contact>\n"
       "<inertial><mass value='0.1'/></inertial>\n"
       "<visual><geometry><mesh filename='cube.obj' scale='2 2 2'/></geometry>"
       "<material name='m'><color rgba='1 0 0 1'/></material></visual>\n"
       "<collision><geometry><mesh filename='cube.obj' scale='1.5'/></geometry></collision>\n"
       "</link></robot>\n");
  save(dir, "urdf", "mass_only.urdf", "<robot><link><inertial><mass value='0.25'/></inertial></link></robot>\n");

  std::ifstream example(fs::path(DEEPBIN_SOURCE_DIR) / "configs" / "default.toml");
  std::ostringstream example_text;
  example_text << example.rdbuf();
  save(dir, "config", "default.toml", example_text.str());
  save(dir, "config", "partial.toml", "[sim]\nerp = 0.3\n[sim.crate]\ninner_size_m = 0.2\n[planner]\nsampled_ranks = [1, 2]\n");
  save(dir, "config", "dump.toml", dumpRunConfig(RunConfig{}));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seed_corpus CORPUS_DIR\n";
    return 2;
  }
  const fs::path dir = argv[1];
  const transport::MessageHeader header{1700000000000000, 1, 5, 2};
  messageSeeds(dir, header);
  resultSeeds(dir, header);
  simInfoSeeds(dir);
  plannerSeeds(dir);
  simActionSeeds(dir, header);
  agentSeeds(dir);
  meshSeeds(dir);
  urdfAndConfigSeeds(dir);
  return 0;
}
