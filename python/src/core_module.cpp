// deepbin._core: the pybind11 module under the Python package. A Simulator owns a run's
// catalog, grasp database (the C++ tools' cache file) and a BinPickingSession, and hands
// Python fixed-size NumPy observations, step results as dicts, RGB snapshots and depth
// images (OSMesa). C++ errors become Python exceptions naming what was wrong; the GIL stays
// held throughout, since ODE's random generator and per-thread data are process-global.
#include "config/run_catalog.hpp"
#include "config/run_config.hpp"
#include "config/config_identity.hpp"
#include "evaluation/episode_stats.hpp"
#include "graspdb/grasp_database.hpp"
#include "render/pile_scene.hpp"
#include "rollout/bin_picking_session.hpp"
#include "rollout/episode_runner.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace py = pybind11;

namespace deepbin::python {
namespace {

// Columns of the candidate descriptor array, in order (float64).
const std::vector<std::string> kCandidateFeatures = {
    "x_m",            // grasp centre / push start (fingertip centre), crate frame
    "y_m",
    "z_m",            // grasp depth: the grasp centre's height; push: the fingertips' height
    "theta_rad",      // jaw axis angle about z
    "p_grasp",        // success probability (push, removal: 0 / 1)
    "tilt_rad",       // angle of the approach from straight down
    "opening_m",      // jaw opening at the grasp (push: 0)
    "push_dx",        // push direction (unit, horizontal); grasp: 0
    "push_dy",
    "push_length_m",  // push: distance moved; grasp: 0
    "qw",             // gripper orientation (crate frame from gripper frame)
    "qx",
    "qy",
    "qz",
    "item_z_m",       // the target item's centre-of-mass height
};
// Columns of the item pose array (float64): position then orientation (w, x, y, z).
const std::vector<std::string> kItemPoseFields = {"x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"};

const char* kindName(GraspAction::Kind kind) {
  switch (kind) {
    case GraspAction::Kind::Grasp: return "grasp";
    case GraspAction::Kind::Push: return "push";
    case GraspAction::Kind::OracleRemove: return "oracle_remove";
    case GraspAction::Kind::NoCandidate: return "no_candidate";
  }
  return "unknown";
}

// Candidate kinds in the observation: 0 is padding.
std::int8_t kindCode(GraspAction::Kind kind) {
  switch (kind) {
    case GraspAction::Kind::Grasp: return 1;
    case GraspAction::Kind::Push: return 2;
    case GraspAction::Kind::OracleRemove: return 3;
    case GraspAction::Kind::NoCandidate: return 0;
  }
  return 0;
}

std::vector<py::ssize_t> shape(std::initializer_list<int> dims) {
  return std::vector<py::ssize_t>(dims.begin(), dims.end());
}

py::dict recordToDict(const EpisodeRecord& r) {
  py::dict d;
  // The keys of the pile as in episodes.csv: None when unknown (no simulator worker in-process).
  d["seed"] = r.seed ? py::object(py::int_(*r.seed)) : py::object(py::none());
  d["worker_id"] = r.worker_id ? py::object(py::int_(*r.worker_id)) : py::object(py::none());
  d["episode_id"] = r.episode_id;
  d["steps"] = r.steps;
  d["discounted_return"] = r.discounted_return;
  d["undiscounted_return"] = r.undiscounted_return;
  d["removed"] = r.removed;
  d["fell_out"] = r.fell_out;
  d["grasp_attempts"] = r.grasp_attempts;
  d["grasp_successes"] = r.grasp_successes;
  d["pushes"] = r.pushes;
  d["actions"] = r.actions;
  d["items_at_start"] = r.items_at_start;
  d["clearance"] = r.clearance;
  d["robot_time_s"] = r.robot_time_s;
  d["termination"] = toString(r.termination);
  d["wall_s"] = r.wall_s;
  return d;
}

py::dict cameraToDict(const render::Camera& c) {
  py::dict d;
  d["eye_m"] = std::vector<double>{c.eye_m.x(), c.eye_m.y(), c.eye_m.z()};
  d["target_m"] = std::vector<double>{c.target_m.x(), c.target_m.y(), c.target_m.z()};
  d["up"] = std::vector<double>{c.up.x(), c.up.y(), c.up.z()};
  d["vertical_fov_rad"] = c.vertical_fov_rad;
  d["near_m"] = c.near_m;
  d["far_m"] = c.far_m;
  return d;
}

Eigen::Vector3d vector3(const py::handle& h, const char* what) {
  const auto v = h.cast<std::vector<double>>();
  if (v.size() != 3) throw py::value_error(fmt::format("{} must have 3 numbers, got {}", what, v.size()));
  return {v[0], v[1], v[2]};
}

render::Camera cameraFromDict(const py::dict& d) {
  render::Camera c;
  c.eye_m = vector3(d["eye_m"], "camera eye_m");
  c.target_m = vector3(d["target_m"], "camera target_m");
  c.up = vector3(d["up"], "camera up");
  c.vertical_fov_rad = d["vertical_fov_rad"].cast<double>();
  c.near_m = d["near_m"].cast<double>();
  c.far_m = d["far_m"].cast<double>();
  return c;
}

/// A run's catalog, grasp database and one session over them, plus lazily made renderers.
class Simulator {
 public:
  Simulator(const std::string& config_path, const std::string& catalog_dir, int items, const std::string& graspdb_cache,
            int build_threads)
      : config_(loadRunConfigOrDefaults(config_path)) {
    if (items < 0) throw py::value_error(fmt::format("items must be >= 1 (0: the config's), got {}", items));
    if (items > 0) config_.sim.items_per_episode = items;
    config_.sim.validate();
    catalog_ = std::make_unique<Catalog>(loadRunCatalog(catalog_dir, config_));
    if (catalog_->items.empty()) {
      throw CatalogError(fmt::format("catalog '{}' has no usable item ({} rejected{})",
                                     catalog_dir.empty() ? "builtin" : catalog_dir, catalog_->rejected.size(),
                                     catalog_->rejected.empty() ? "" : ": " + catalog_->rejected.front().reason));
    }
    if (static_cast<int>(catalog_->items.size()) < config_.sim.items_per_episode) {
      throw py::value_error(fmt::format("catalog '{}' has {} usable items, fewer than the {} items per episode",
                                        catalog_dir.empty() ? "builtin" : catalog_dir, catalog_->items.size(),
                                        config_.sim.items_per_episode));
    }
    GraspDatabaseOrigin origin{true, "no cache file given"};
    database_ = std::make_unique<GraspDatabase>(
        graspdb_cache.empty()
            ? buildGraspDatabase(*catalog_, config_.gripper, config_.grasps, build_threads)
            : loadOrBuildGraspDatabase(graspdb_cache, *catalog_, config_.gripper, config_.grasps, build_threads, &origin));
    graspdb_rebuilt_ = origin.rebuilt;
    graspdb_reason_ = origin.reason;
    setup_.catalog = catalog_.get();
    setup_.database = database_.get();
    setup_.sim = config_.sim;
    setup_.gripper = config_.gripper;
    setup_.planner = config_.planner;
    setup_.time_model = config_.metrics;
    session_ = std::make_unique<BinPickingSession>(setup_);
  }

  void reset(std::uint64_t seed, std::int64_t episode_id, bool oracle) {
    session_->reset(seed, episode_id, oracle ? CandidateSource::Oracle : CandidateSource::Planner);
  }

  /// items: sequence of (item_id, (x, y, z), (qw, qx, qy, qz)).
  void placePile(const py::sequence& items, std::int64_t episode_id, bool oracle) {
    std::vector<ItemPose> poses;
    for (std::size_t i = 0; i < items.size(); ++i) {
      const py::sequence entry = items[i].cast<py::sequence>();
      if (entry.size() != 3) {
        throw py::value_error(fmt::format("pile item {}: expected (item_id, (x, y, z), (qw, qx, qy, qz)), got {} fields",
                                          i, entry.size()));
      }
      ItemPose pose;
      pose.item_id = entry[0].cast<int>();
      pose.position_m = vector3(entry[1], "pile item position");
      const auto q = entry[2].cast<std::vector<double>>();
      if (q.size() != 4) throw py::value_error(fmt::format("pile item {}: quaternion needs 4 numbers, got {}", i, q.size()));
      pose.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
      const double norm = pose.orientation.norm();
      if (!pose.position_m.allFinite() || !std::isfinite(norm) || std::abs(norm - 1.0) > 1e-6) {
        throw py::value_error(fmt::format("pile item {} (id {}): position must be finite and the quaternion of norm 1 "
                                          "(norm {})", i, pose.item_id, norm));
      }
      poses.push_back(pose);
    }
    if (static_cast<int>(poses.size()) > config_.sim.items_per_episode) {
      throw py::value_error(fmt::format("a pile of {} items is more than the {} items per episode", poses.size(),
                                        config_.sim.items_per_episode));
    }
    session_->placePile(poses, episode_id, oracle ? CandidateSource::Oracle : CandidateSource::Planner);
  }

  py::dict step(int index) {
    const std::vector<Candidate>& candidates = session_->candidates();
    const bool chosen = index >= 0 && index < static_cast<int>(candidates.size());
    const double p_grasp = chosen ? candidates[static_cast<std::size_t>(index)].action.p_grasp : 0.0;
    const StepResult& r = session_->step(index);
    py::dict d;
    d["reward"] = r.reward;
    d["p_grasp"] = p_grasp;
    d["done"] = r.done;
    d["termination"] = toString(r.termination);
    d["action_kind"] = kindName(r.action_kind);
    d["target_item_id"] = r.target_item_id;
    d["grasp_succeeded"] = r.grasp_succeeded;
    d["removed_ids"] = r.removed_ids;
    d["fell_out_ids"] = r.fell_out_ids;
    d["target_was_stuck"] = r.target_was_stuck;
    return d;
  }

  /// The current state as fixed-size arrays (fresh every call).
  py::dict observation(int max_items, int max_candidates) const {
    if (max_items < 1 || max_candidates < 1) {
      throw py::value_error(fmt::format("max_items {} and max_candidates {} must be >= 1", max_items, max_candidates));
    }
    const PileState& state = session_->state();
    const std::vector<Candidate>& candidates = session_->candidates();
    if (static_cast<int>(state.items.size()) > max_items) {
      throw py::value_error(fmt::format("the pile has {} items, more than max_items {}", state.items.size(), max_items));
    }
    // (Shapes as vectors: pybind11 2.10's array_t(int) gives a 1-D array of stride 0.)
    py::array_t<std::int64_t> item_ids(shape({max_items}));
    py::array_t<std::int8_t> item_mask(shape({max_items}));
    py::array_t<double> item_poses(shape({max_items, static_cast<int>(kItemPoseFields.size())}));
    auto ids = item_ids.mutable_unchecked<1>();
    auto mask = item_mask.mutable_unchecked<1>();
    auto poses = item_poses.mutable_unchecked<2>();
    for (int i = 0; i < max_items; ++i) {
      const bool present = i < static_cast<int>(state.items.size());
      ids(i) = present ? state.items[static_cast<std::size_t>(i)].item_id : -1;
      mask(i) = present ? 1 : 0;
      for (int k = 0; k < poses.shape(1); ++k) poses(i, k) = 0.0;
      if (!present) continue;
      const ItemPose& p = state.items[static_cast<std::size_t>(i)];
      const Eigen::Vector3d& x = p.position_m;
      const Eigen::Quaterniond& q = p.orientation;
      const double values[7] = {x.x(), x.y(), x.z(), q.w(), q.x(), q.y(), q.z()};
      for (int k = 0; k < 7; ++k) poses(i, k) = values[k];
    }
    const int features = static_cast<int>(kCandidateFeatures.size());
    py::array_t<double> descriptors(shape({max_candidates, features}));
    py::array_t<std::int8_t> kinds(shape({max_candidates})), action_mask(shape({max_candidates}));
    py::array_t<std::int64_t> cand_items(shape({max_candidates})), cand_slots(shape({max_candidates}));
    auto desc = descriptors.mutable_unchecked<2>();
    auto kind = kinds.mutable_unchecked<1>();
    auto amask = action_mask.mutable_unchecked<1>();
    auto citem = cand_items.mutable_unchecked<1>();
    auto cslot = cand_slots.mutable_unchecked<1>();
    for (int i = 0; i < max_candidates; ++i) {
      for (int k = 0; k < features; ++k) desc(i, k) = 0.0;
      const bool present = i < static_cast<int>(candidates.size());
      kind(i) = 0;
      amask(i) = present ? 1 : 0;
      citem(i) = -1;
      cslot(i) = -1;
      if (!present) continue;
      const Candidate& c = candidates[static_cast<std::size_t>(i)];
      const GraspAction& a = c.action;
      kind(i) = kindCode(a.kind);
      citem(i) = a.item_id;
      cslot(i) = c.slot;
      const bool push = a.kind == GraspAction::Kind::Push;
      const double item_z = c.slot >= 0 && c.slot < static_cast<int>(state.items.size())
                                ? state.items[static_cast<std::size_t>(c.slot)].position_m.z()
                                : 0.0;
      const Eigen::Quaterniond& q = a.gripper_orientation;
      const double values[15] = {a.x_m,
                                 a.y_m,
                                 a.depth_m,
                                 a.theta_rad,
                                 a.p_grasp,
                                 a.kind == GraspAction::Kind::OracleRemove ? 0.0 : approachTiltRad(a),
                                 a.opening_m,
                                 push ? a.push_direction.x() : 0.0,
                                 push ? a.push_direction.y() : 0.0,
                                 push ? a.push_length_m : 0.0,
                                 q.w(),
                                 q.x(),
                                 q.y(),
                                 q.z(),
                                 item_z};
      for (int k = 0; k < features; ++k) desc(i, k) = values[k];
    }
    py::dict obs;
    obs["item_ids"] = item_ids;
    obs["item_mask"] = item_mask;
    obs["item_poses"] = item_poses;
    obs["candidates"] = descriptors;
    obs["candidate_kinds"] = kinds;
    obs["candidate_item_ids"] = cand_items;
    obs["candidate_slots"] = cand_slots;
    obs["action_mask"] = action_mask;
    return obs;
  }

  py::array_t<std::uint8_t> renderRgb(int width, int height, const std::string& view) {
    render::PileRenderer& renderer = rendererOf(rgb_renderers_, width, height);
    const render::Image image = renderer.render(session_->state(), render::SnapshotMarks{}, render::cameraViewFromString(view));
    py::array_t<std::uint8_t> out(shape({height, width, 3}));
    std::memcpy(out.mutable_data(), image.rgb.data(), image.rgb.size());
    return out;
  }

  py::array_t<float> renderDepth(int width, int height, double camera_height_m) {
    render::PileRenderer& renderer = rendererOf(depth_renderers_, width, height);
    const render::DepthImage depth =
        renderer.renderDepth(session_->state(), render::overheadDepthCamera(config_.sim.crate, camera_height_m));
    py::array_t<float> out(shape({height, width}));
    std::memcpy(out.mutable_data(), depth.depth_m.data(), depth.depth_m.size() * sizeof(float));
    return out;
  }

  py::dict depthCamera(double camera_height_m) const {
    return cameraToDict(render::overheadDepthCamera(config_.sim.crate, camera_height_m));
  }
  py::dict renderCamera(const std::string& view) const {
    return cameraToDict(render::cameraFor(render::cameraViewFromString(view), config_.sim.crate));
  }

  /// Episodes of a named policy run by the C++ loop itself (EpisodeRunner, `bench episodes`).
  py::list runEpisodes(const std::string& policy, std::uint64_t seed, std::int64_t first_episode, int count,
                       int workers, const std::string& checkpoint) {
    const RolloutPolicy parsed = parseRolloutPolicy(policy, checkpoint);
    std::vector<RolloutEpisode> episodes;
    if (workers == 1) {
      if (!runner_) runner_ = std::make_unique<EpisodeRunner>(setup_);
      for (int i = 0; i < count; ++i) episodes.push_back(runner_->run(parsed, seed, first_episode + i));
    } else {
      episodes = deepbin::runEpisodes(setup_, parsed, seed, first_episode, count, workers);
    }
    py::list out;
    for (const RolloutEpisode& e : episodes) {
      py::dict d = recordToDict(e.record);
      d["candidates_per_step"] = e.candidates_per_step;
      d["items_left"] = e.items_left;
      out.append(d);
    }
    return out;
  }

  py::dict record() const { return recordToDict(session_->record(0.0)); }
  int numCandidates() const { return static_cast<int>(session_->candidates().size()); }
  bool done() const { return session_->done(); }
  bool running() const { return session_->running(); }
  int stepIndex() const { return session_->state().step_index; }
  std::int64_t episodeId() const { return session_->state().episode_id; }
  int itemsAtStart() const { return session_->itemsAtStart(); }
  int itemsInCrate() const { return static_cast<int>(session_->state().items.size()); }
  int itemsPerEpisode() const { return config_.sim.items_per_episode; }
  double gamma() const { return config_.sim.gamma; }
  int maxStepsPerEpisode() const { return config_.sim.max_steps; }
  /// The most candidates a state can have: one grasp per item, plus pushes_per_item pushes of
  /// each of the push_items highest items when pushes are on.
  int candidateBound() const {
    const int items = config_.sim.items_per_episode;
    const PlannerConfig& p = config_.planner;
    return items + (p.pushes ? std::min(items, p.push_items) * p.pushes_per_item : 0);
  }
  std::vector<std::string> itemNames() const {
    std::vector<std::string> names;
    for (const ItemModel& item : catalog_->items) names.push_back(item.name);
    return names;
  }
  std::string configToml() const { return dumpRunConfig(config_); }
  std::string catalogHash() const { return fmt::format("{:016x}", catalog_->hash()); }
  bool graspdbRebuilt() const { return graspdb_rebuilt_; }
  const std::string& graspdbReason() const { return graspdb_reason_; }
  double crateInnerSize() const { return config_.sim.crate.inner_size_m; }
  double crateWall() const { return config_.sim.crate.wall_m; }

 private:
  render::PileRenderer& rendererOf(std::map<std::pair<int, int>, std::unique_ptr<render::PileRenderer>>& cache,
                                   int width, int height) {
    if (width < 1 || height < 1 || width > 4096 || height > 4096) {
      throw py::value_error(fmt::format("image size {} x {} px must be in 1..4096", width, height));
    }
    auto& slot = cache[{width, height}];
    if (!slot) slot = std::make_unique<render::PileRenderer>(*catalog_, config_.sim.crate, config_.gripper, width, height);
    return *slot;
  }

  RunConfig config_;
  std::unique_ptr<Catalog> catalog_;
  std::unique_ptr<GraspDatabase> database_;
  bool graspdb_rebuilt_ = true;
  std::string graspdb_reason_;
  RolloutSetup setup_;
  std::unique_ptr<BinPickingSession> session_;
  std::unique_ptr<EpisodeRunner> runner_;
  std::map<std::pair<int, int>, std::unique_ptr<render::PileRenderer>> rgb_renderers_, depth_renderers_;
};

}  // namespace
}  // namespace deepbin::python

PYBIND11_MODULE(_core, m) {
  using deepbin::python::Simulator;
  m.doc() = "deepbin's C++ simulator, planner and renderer (use deepbin.envs.BinPickingEnv)";
  spdlog::set_level(spdlog::level::warn);

  // C++ errors -> Python exceptions (pybind11 maps std::invalid_argument to ValueError and
  // std::runtime_error to RuntimeError; these say more).
  py::register_exception<deepbin::ConfigError>(m, "ConfigError", PyExc_ValueError);
  py::register_exception<deepbin::CatalogError>(m, "CatalogError", PyExc_ValueError);
  py::register_exception<deepbin::InvalidAction>(m, "InvalidAction", PyExc_ValueError);
  py::register_exception<deepbin::render::RenderError>(m, "RenderError", PyExc_RuntimeError);

  m.attr("CANDIDATE_FEATURES") = deepbin::python::kCandidateFeatures;
  m.attr("ITEM_POSE_FIELDS") = deepbin::python::kItemPoseFields;
  m.def("set_log_level", [](const std::string& level) { spdlog::set_level(spdlog::level::from_str(level)); },
        py::arg("level"), "spdlog level of the C++ side: trace, debug, info, warn, err, critical, off");
  m.def(
      "graspdb_cache_file_name",
      [](const std::string& catalog, const std::string& config, const std::string& /*default_config*/) {
        return deepbin::graspdbCacheFileName(catalog, config);
      },
      py::arg("catalog"), py::arg("config"), py::arg("default_config") = "",
      "The grasp database cache file's name (config/config_identity.hpp) for a catalog folder ('': built-in) and a "
      "config file ('': every default); default_config is accepted and unused (the defaults are the C++ structs', "
      "which configs/default.toml equals)");
  m.def(
      "project_to_pixel",
      [](const py::dict& camera, int width, int height, const py::sequence& point) {
        const Eigen::Vector2d px = deepbin::render::projectToPixel(deepbin::python::cameraFromDict(camera), width, height,
                                                                   deepbin::python::vector3(point, "point"));
        return std::vector<double>{px.x(), px.y()};
      },
      py::arg("camera"), py::arg("width"), py::arg("height"), py::arg("point_m"),
      "Pixel (x right, y down from the top-left corner) of a crate-frame point in an image of the camera");

  m.def(
      "lit_color",
      [](const std::vector<float>& rgb, const std::vector<double>& normal) {
        if (rgb.size() != 3 || normal.size() != 3) throw py::value_error("lit_color: rgb and normal need 3 numbers each");
        const Eigen::Vector3f c = deepbin::render::litColor(deepbin::render::Lighting{}, {rgb[0], rgb[1], rgb[2]},
                                                            Eigen::Vector3d(normal[0], normal[1], normal[2]).normalized());
        return std::vector<float>{c.x(), c.y(), c.z()};
      },
      py::arg("rgb"), py::arg("normal"), "The colour (0..1) render() gives a face of colour rgb with this normal");
  namespace colors = deepbin::render::colors;
  m.attr("FLOOR_RGB") = std::vector<float>{colors::kFloor.x(), colors::kFloor.y(), colors::kFloor.z()};
  m.attr("WALL_RGB") = std::vector<float>{colors::kWall.x(), colors::kWall.y(), colors::kWall.z()};
  const Eigen::Vector3f background = deepbin::render::Scene{}.background_rgb;
  m.attr("BACKGROUND_RGB") = std::vector<float>{background.x(), background.y(), background.z()};

  py::class_<Simulator>(m, "Simulator")
      .def(py::init<const std::string&, const std::string&, int, const std::string&, int>(), py::arg("config") = "",
           py::arg("catalog") = "", py::arg("items") = 0, py::arg("graspdb_cache") = "", py::arg("build_threads") = 0)
      .def("reset", &Simulator::reset, py::arg("seed"), py::arg("episode_id"), py::arg("oracle") = false)
      .def("place_pile", &Simulator::placePile, py::arg("items"), py::arg("episode_id") = 0, py::arg("oracle") = false)
      .def("step", &Simulator::step, py::arg("index"))
      .def("observation", &Simulator::observation, py::arg("max_items"), py::arg("max_candidates"))
      .def("render_rgb", &Simulator::renderRgb, py::arg("width") = 640, py::arg("height") = 480, py::arg("view") = "oblique")
      .def("render_depth", &Simulator::renderDepth, py::arg("width"), py::arg("height"), py::arg("camera_height_m") = 0.5)
      .def("depth_camera", &Simulator::depthCamera, py::arg("camera_height_m") = 0.5)
      .def("render_camera", &Simulator::renderCamera, py::arg("view") = "oblique")
      .def("run_episodes", &Simulator::runEpisodes, py::arg("policy"), py::arg("seed"), py::arg("first_episode"),
           py::arg("count"), py::arg("workers") = 1, py::arg("checkpoint") = "")
      .def("record", &Simulator::record)
      .def_property_readonly("num_candidates", &Simulator::numCandidates)
      .def_property_readonly("done", &Simulator::done)
      .def_property_readonly("running", &Simulator::running)
      .def_property_readonly("step_index", &Simulator::stepIndex)
      .def_property_readonly("episode_id", &Simulator::episodeId)
      .def_property_readonly("items_at_start", &Simulator::itemsAtStart)
      .def_property_readonly("items_in_crate", &Simulator::itemsInCrate)
      .def_property_readonly("items_per_episode", &Simulator::itemsPerEpisode)
      .def_property_readonly("gamma", &Simulator::gamma)
      .def_property_readonly("max_steps", &Simulator::maxStepsPerEpisode)
      .def_property_readonly("candidate_bound", &Simulator::candidateBound)
      .def_property_readonly("item_names", &Simulator::itemNames)
      .def_property_readonly("config_toml", &Simulator::configToml)
      .def_property_readonly("catalog_hash", &Simulator::catalogHash)
      .def_property_readonly("graspdb_rebuilt", &Simulator::graspdbRebuilt)
      .def_property_readonly("graspdb_reason", &Simulator::graspdbReason)
      .def_property_readonly("crate_inner_size_m", &Simulator::crateInnerSize)
      .def_property_readonly("crate_wall_m", &Simulator::crateWall);
}
