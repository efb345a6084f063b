// Matching of states, actions and results into removals, the bounded render queue, and
// the files written per removal, per episode and per run.
#include "render/snapshot_recorder.hpp"

#include "files/atomic_file.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

namespace deepbin::render {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

const char* kindName(GraspAction::Kind kind) {
  switch (kind) {
    case GraspAction::Kind::Grasp: return "grasp";
    case GraspAction::Kind::OracleRemove: return "oracle remove";
    case GraspAction::Kind::NoCandidate: return "no candidate";
    case GraspAction::Kind::Push: return "push";
  }
  return "?";
}

std::string idList(const std::vector<int>& ids) {
  if (ids.empty()) return "-";
  std::string s;
  for (int id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s;
}

std::string episodeStem(int worker_id, std::int64_t episode_id) {
  return (worker_id != 0 ? fmt::format("w{}_", worker_id) : std::string()) + fmt::format("ep{:04d}", episode_id);
}

}  // namespace

std::string SnapshotRecorder::snapshotName(int worker_id, std::int64_t episode_id, int step_index,
                                           const std::string& which) {
  return fmt::format("{}_step{:02d}_{}.png", episodeStem(worker_id, episode_id), step_index, which);
}

SnapshotRecorder::SnapshotRecorder(const Catalog& catalog, const CrateConfig& crate,
                                   const ParallelJawGripper& gripper, RecorderOptions options)
    : catalog_(catalog), crate_(crate), gripper_(gripper), options_(std::move(options)) {
  if (options_.out_dir.empty()) throw std::invalid_argument("SnapshotRecorder: out_dir is empty");
  if (options_.queue_capacity < 1) throw std::invalid_argument("SnapshotRecorder: queue_capacity must be >= 1");
  if (options_.sheet_columns < 1 || options_.sheet_downscale < 1) {
    throw std::invalid_argument(fmt::format("SnapshotRecorder: sheet_columns {} and sheet_downscale {} must be >= 1",
                                            options_.sheet_columns, options_.sheet_downscale));
  }
  std::filesystem::create_directories(options_.out_dir);
  // The GL context is created on the worker thread that uses it; report a failure here.
  std::mutex ready_mutex;
  std::condition_variable ready_cv;
  bool ready = false;
  std::string error;
  worker_ = std::thread([&, this] {
    try {
      renderer_ = std::make_unique<PileRenderer>(catalog_, crate_, gripper_, options_.width_px, options_.height_px);
    } catch (const std::exception& e) {
      error = e.what();
    }
    {
      std::lock_guard<std::mutex> lock(ready_mutex);
      ready = true;
    }
    ready_cv.notify_one();
    if (renderer_) workerLoop();
  });
  std::unique_lock<std::mutex> lock(ready_mutex);
  ready_cv.wait(lock, [&] { return ready; });
  if (!error.empty()) {
    lock.unlock();
    worker_.join();
    throw RenderError("SnapshotRecorder: " + error);
  }
}

SnapshotRecorder::~SnapshotRecorder() {
  try {
    finish();
  } catch (const std::exception& e) {
    spdlog::error("SnapshotRecorder: {}", e.what());
  }
}

void SnapshotRecorder::onPileState(int worker_id, const PileState& state) {
  std::lock_guard<std::mutex> lock(input_mutex_);
  {
    std::lock_guard<std::mutex> q(queue_mutex_);
    ++stats_.pile_states;
  }
  if (options_.only_episode >= 0 && state.episode_id != options_.only_episode) return;
  WorkerTrack& track = tracks_[worker_id];
  const auto key = std::make_pair(state.episode_id, state.step_index);
  track.states.emplace(key, state);  // a re-published state is identical: keep the first
  // Results waiting for this state, and older ones whose next state was lost.
  std::vector<std::pair<std::int64_t, int>> waiting;
  for (const auto& [k, result] : track.results) waiting.push_back(k);
  for (const auto& k : waiting) {
    if (k.first == key.first && k.second + 1 == key.second) tryComplete(worker_id, track, k, false);
    else if (k < key) tryComplete(worker_id, track, k, true);
  }
  prune(track, state.episode_id);
}

void SnapshotRecorder::onAction(int worker_id, std::int64_t episode_id, int step_index, const GraspAction& action) {
  std::lock_guard<std::mutex> lock(input_mutex_);
  {
    std::lock_guard<std::mutex> q(queue_mutex_);
    ++stats_.actions;
  }
  if (options_.only_episode >= 0 && episode_id != options_.only_episode) return;
  tracks_[worker_id].actions.emplace(std::make_pair(episode_id, step_index), action);
}

void SnapshotRecorder::onStepResult(int worker_id, std::int64_t episode_id, int step_index, const StepResult& result) {
  std::lock_guard<std::mutex> lock(input_mutex_);
  {
    std::lock_guard<std::mutex> q(queue_mutex_);
    ++stats_.step_results;
  }
  if (options_.only_episode >= 0 && episode_id != options_.only_episode) return;
  WorkerTrack& track = tracks_[worker_id];
  const auto key = std::make_pair(episode_id, step_index);
  if (track.done.count(key) || track.results.count(key)) return;  // re-sent
  track.results.emplace(key, result);
  tryComplete(worker_id, track, key, false);
}

void SnapshotRecorder::tryComplete(int worker_id, WorkerTrack& track, std::pair<std::int64_t, int> key, bool force) {
  const auto result_it = track.results.find(key);
  if (result_it == track.results.end()) return;
  const StepResult& result = result_it->second;
  const auto next_it = track.states.find({key.first, key.second + 1});
  if (next_it == track.states.end() && !result.done && !force) return;  // wait for the next state
  const auto before_it = track.states.find(key);
  const bool is_removal = result.action_kind != GraspAction::Kind::NoCandidate;
  if (is_removal && before_it == track.states.end()) {
    std::lock_guard<std::mutex> q(queue_mutex_);
    ++stats_.removals_missing_state;
  } else if (is_removal) {
    Removal removal;
    removal.worker_id = worker_id;
    removal.before = before_it->second;
    if (next_it != track.states.end()) removal.after = next_it->second;
    if (const auto a = track.actions.find(key); a != track.actions.end()) removal.action = a->second;
    removal.result = result;
    {
      std::lock_guard<std::mutex> q(queue_mutex_);
      ++stats_.removals_seen;
    }
    Job job;
    job.removal = std::move(removal);
    job.worker_id = worker_id;
    enqueue(std::move(job), true);
  }
  if (result.done) {
    Job job;
    job.worker_id = worker_id;
    job.finalize_episode = key.first;
    enqueue(std::move(job), false);
  }
  track.done.insert(key);
  track.results.erase(result_it);
}

void SnapshotRecorder::enqueue(Job job, bool droppable) {
  {
    std::lock_guard<std::mutex> q(queue_mutex_);
    if (droppable) {
      std::size_t pending = 0;
      for (const Job& j : queue_) pending += j.removal ? 1 : 0;
      if (pending >= options_.queue_capacity) {
        ++stats_.removals_dropped;
        const std::int64_t n = stats_.removals_dropped;
        if (n <= 5 || (n & (n - 1)) == 0) spdlog::info("render queue full: removal dropped (#{} so far)", n);
        return;
      }
    }
    queue_.push_back(std::move(job));
  }
  queue_cv_.notify_one();
}

void SnapshotRecorder::prune(WorkerTrack& track, std::int64_t episode_id) {
  // Keep the current and the previous episode; everything older is finished or lost.
  auto old = [&](const auto& kv) { return kv.first.first < episode_id - 1; };
  for (auto it = track.states.begin(); it != track.states.end();) it = old(*it) ? track.states.erase(it) : std::next(it);
  for (auto it = track.actions.begin(); it != track.actions.end();) it = old(*it) ? track.actions.erase(it) : std::next(it);
  for (auto it = track.done.begin(); it != track.done.end();) it = it->first < episode_id - 1 ? track.done.erase(it) : std::next(it);
}

void SnapshotRecorder::workerLoop() {
  while (true) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stopping and drained
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    try {
      if (job.removal) renderRemoval(*job.removal);
      else finalizeEpisode(job.worker_id, job.finalize_episode);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> q(queue_mutex_);
      ++stats_.render_failures;
      spdlog::error("render failed: {}", e.what());
    }
  }
  try {
    for (auto& [key, record] : episodes_) {
      if (!record.finished) finalizeEpisode(key.first, key.second);
    }
    writeIndex();
    writeSummary();
  } catch (const std::exception& e) {
    spdlog::error("writing the episode pages failed: {}", e.what());
  }
}

void SnapshotRecorder::renderRemoval(const Removal& removal) {
  const PileState& before = removal.before;
  const StepResult& result = removal.result;
  SnapshotMarks before_marks;
  before_marks.target_item_id = result.target_item_id;
  before_marks.grasp = removal.action;
  before_marks.grasp_failed = result.action_kind == GraspAction::Kind::Grasp && !result.grasp_succeeded;
  SnapshotMarks after_marks;
  after_marks.grasp_failed = before_marks.grasp_failed;
  for (const ItemPose& p : before.items) {
    if (std::find(result.fell_out_ids.begin(), result.fell_out_ids.end(), p.item_id) != result.fell_out_ids.end()) {
      after_marks.fell_out.push_back(p);
    }
  }
  const PileState after = removal.after ? *removal.after : pileWithout(before, result);

  EpisodeRecord& record = episodes_[{removal.worker_id, before.episode_id}];
  EpisodeRecord::Step step;
  step.removal = removal;
  const std::pair<const PileState*, const SnapshotMarks*> views[2] = {{&before, &before_marks}, {&after, &after_marks}};
  for (int k = 0; k < 2; ++k) {
    const std::string name = snapshotName(removal.worker_id, before.episode_id, before.step_index, k == 0 ? "before" : "after");
    auto t0 = Clock::now();
    Image image = renderer_->render(*views[k].first, *views[k].second, options_.view);
    const double render_ms = msSince(t0);
    t0 = Clock::now();
    writePng(options_.out_dir / name, image);
    const double png_ms = msSince(t0);
    record.tiles.push_back(downscale(image, options_.sheet_downscale));
    (k == 0 ? step.before_file : step.after_file) = name;
    std::lock_guard<std::mutex> q(queue_mutex_);
    stats_.render_ms.push_back(render_ms);
    stats_.png_ms.push_back(png_ms);
    ++stats_.images_written;
  }
  record.steps.push_back(std::move(step));
  std::lock_guard<std::mutex> q(queue_mutex_);
  ++stats_.removals_rendered;
}

void SnapshotRecorder::finalizeEpisode(int worker_id, std::int64_t episode_id) {
  auto it = episodes_.find({worker_id, episode_id});
  if (it == episodes_.end() || it->second.steps.empty()) return;  // nothing rendered (all dropped)
  EpisodeRecord& record = it->second;
  record.finished = true;
  const std::string stem = episodeStem(worker_id, episode_id);
  writePng(options_.out_dir / (stem + "_sheet.png"), contactSheet(record.tiles, options_.sheet_columns, 4, {255, 255, 255}));
  // The animation: the snapshots in order, cycled by a few lines of JavaScript.
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<!-- deepbin: animation of " << stem << " (before/after of each removal) -->\n"
       << "<html><head><meta charset=\"utf-8\"><title>" << stem << "</title></head><body>\n"
       << "<p id=\"caption\"></p><img id=\"frame\" width=\"640\" height=\"480\">\n<script>\nconst frames = [\n";
  for (const auto& step : record.steps) {
    html << "  \"" << step.before_file << "\",\n  \"" << step.after_file << "\",\n";
  }
  html << "];\nlet i = 0;\nfunction show() {\n  document.getElementById('frame').src = frames[i];\n"
       << "  document.getElementById('caption').textContent = frames[i];\n  i = (i + 1) % frames.length;\n}\n"
       << "show();\nsetInterval(show, 700);\n</script>\n</body></html>\n";
  writeFileAtomically(options_.out_dir / (stem + "_animation.html"), html.str());
  std::lock_guard<std::mutex> q(queue_mutex_);
  ++stats_.episodes_finalized;
}

void SnapshotRecorder::writeIndex() {
  std::ostringstream md;
  md << "# Snapshots\n\n"
     << "Each removal or push: `*_before.png` (target item outlined in white; the gripper at the grasp pose "
     << "with fingers at the grasp opening, palm and wrist stub, tilted with the approach; a push: the closed "
     << "gripper at its start and a magenta arrow of the push) and `*_after.png` (items that fell out drawn in "
     << "red at their last pose). A failed grasp has red jaws and a red frame. Per episode: a contact sheet (`*_sheet.png`, before/after pairs in order) and an "
     << "animation (`*_animation.html`, the frames in sequence).\n";
  for (const auto& [key, record] : episodes_) {
    const std::string stem = episodeStem(key.first, key.second);
    double reward = 0.0;
    for (const auto& step : record.steps) reward += step.removal.result.reward;
    md << fmt::format("\n## Episode {} (worker {}): {} removals rendered, total reward {:g}\n\n", key.second, key.first,
                      record.steps.size(), reward);
    md << "![" << stem << " contact sheet](" << stem << "_sheet.png)\n\n[animation](" << stem << "_animation.html)\n\n";
    md << "| step | target | action | outcome | removed | fell out | reward | before | after |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& step : record.steps) {
      const StepResult& r = step.removal.result;
      const bool failed = r.action_kind == GraspAction::Kind::Grasp && !r.grasp_succeeded;
      std::string outcome = failed ? "**failed**" : r.action_kind == GraspAction::Kind::Push ? "pushed" : "succeeded";
      if (r.done) outcome += std::string(", episode ends: ") + toString(r.termination);
      md << fmt::format("| {} | {} ({}) | {} | {} | {} | {} | {:g} | [before]({}) | [after]({}){} |\n",
                        step.removal.before.step_index, r.target_item_id,
                        r.target_item_id >= 0 && r.target_item_id < static_cast<int>(catalog_.items.size())
                            ? catalog_.items[static_cast<std::size_t>(r.target_item_id)].name
                            : std::string("?"),
                        kindName(r.action_kind), outcome, idList(r.removed_ids), idList(r.fell_out_ids), r.reward,
                        step.before_file, step.after_file, step.removal.after ? "" : " (reconstructed)");
    }
  }
  writeFileAtomically(options_.out_dir / "index.md", md.str());
}

void SnapshotRecorder::writeSummary() {
  const RecorderStats s = stats();
  const double dropped_fraction =
      s.removals_seen > 0 ? static_cast<double>(s.removals_dropped) / static_cast<double>(s.removals_seen) : 0.0;
  nlohmann::json j = {
      {"pile_states_received", s.pile_states},
      {"actions_received", s.actions},
      {"step_results_received", s.step_results},
      {"removals_seen", s.removals_seen},
      {"removals_rendered", s.removals_rendered},
      {"removals_dropped", s.removals_dropped},
      {"dropped_fraction", dropped_fraction},
      {"removals_missing_state", s.removals_missing_state},
      {"render_failures", s.render_failures},
      {"images_written", s.images_written},
      {"episodes", s.episodes_finalized},
      {"queue_capacity", options_.queue_capacity},
      {"image_size", {options_.width_px, options_.height_px}},
      {"view", options_.view == CameraView::Top ? "top" : "oblique"},
      {"render_ms_median", median(s.render_ms)},
      {"png_ms_median", median(s.png_ms)},
  };
  writeFileAtomically(options_.out_dir / "render_summary.json", j.dump(2) + "\n");
}

void SnapshotRecorder::finish() {
  if (finished_) return;
  {
    std::lock_guard<std::mutex> lock(input_mutex_);
    for (auto& [worker_id, track] : tracks_) {
      std::vector<std::pair<std::int64_t, int>> waiting;
      for (const auto& [k, result] : track.results) waiting.push_back(k);
      for (const auto& k : waiting) tryComplete(worker_id, track, k, true);
    }
  }
  {
    std::lock_guard<std::mutex> q(queue_mutex_);
    stopping_ = true;
  }
  queue_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  finished_ = true;
}

RecorderStats SnapshotRecorder::stats() const {
  std::lock_guard<std::mutex> q(queue_mutex_);
  return stats_;
}

}  // namespace deepbin::render
