// Writes the seed corpus: a few valid encoded messages per type, small OBJ/STL/PLY meshes,
// URDFs and config files, as fuzz/corpus/<target>/seed_*. Usage: fuzz_make_seed_corpus DIR
#include "fuzz/fuzz_checks.hpp"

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

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seed_corpus CORPUS_DIR\n";
    return 2;
  }
  const fs::path dir = argv[1];
  const transport::MessageHeader header{1700000000000000, 1, 5, 2};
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
  GraspAction oracle;
  oracle.kind = GraspAction::Kind::OracleRemove;
  oracle.item_id = 4;
  saveMessage(dir, "grasp_action", "oracle", transport::toMessage(oracle, header));
  GraspAction none;
  none.kind = GraspAction::Kind::NoCandidate;
  saveMessage(dir, "grasp_action", "no_candidate", transport::toMessage(none, header));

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
  return 0;
}
