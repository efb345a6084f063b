// In-process episode loop (a BinPickingSession driven by a baseline/oracle/dqn policy) and its
// pool of forked workers.
#include "rollout/episode_runner.hpp"

#include "common/hashing.hpp"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <type_traits>

#include <sys/wait.h>
#include <unistd.h>

namespace deepbin {

RolloutPolicy parseRolloutPolicy(const std::string& name, const std::string& checkpoint) {
  RolloutPolicy policy;
  policy.name = name;
  if (name == "dqn") {
    if (checkpoint.empty()) throw std::invalid_argument("policy 'dqn' needs a checkpoint");
    policy.checkpoint = checkpoint;
    return policy;
  }
  if (!checkpoint.empty()) {
    throw std::invalid_argument("a checkpoint ('" + checkpoint + "') is for the dqn policy, not '" + name + "'");
  }
  if (isNonLearningPolicyName(name)) return policy;  // (the Policy itself is made by makeNonLearningPolicy)
  throw std::invalid_argument("unknown policy '" + name +
                              "' (in-process rollouts take random, greedy, greedy_highest, lowest, highest, dqn)");
}

EpisodeRunner::EpisodeRunner(const RolloutSetup& setup) : session_(setup) {}

DqnAgent& EpisodeRunner::agentFor(const std::string& checkpoint) {
  if (!agent_ || agent_checkpoint_ != checkpoint) {
    agent_ = std::make_unique<DqnAgent>(
        DqnAgent::loadCheckpoint(checkpoint, static_cast<int>(session_.sim().catalog().items.size())));
    agent_checkpoint_ = checkpoint;
    policy_.reset();  // a DqnPolicy refers to the agent it was made with
  }
  return *agent_;
}

Policy& EpisodeRunner::policyFor(const RolloutPolicy& policy, std::uint64_t seed) {
  if (policy.isDqn()) {
    DqnAgent& agent = agentFor(policy.checkpoint);
    if (!policy_ || policy_name_ != policy.name) {
      policy_ = std::make_unique<DqnPolicy>(agent, /*explore=*/false, seed);
      policy_name_ = policy.name;
    }
  } else if (!policy_ || policy_name_ != policy.name) {
    policy_ = makeNonLearningPolicy(policy.name);
    policy_name_ = policy.name;
  }
  return *policy_;
}

RolloutEpisode EpisodeRunner::run(const RolloutPolicy& policy, std::uint64_t seed, std::int64_t episode_id) {
  const auto start = std::chrono::steady_clock::now();
  RolloutEpisode out;
  Policy& chooser = policyFor(policy, seed);
  std::mt19937_64 policy_rng = episodePolicyRng(seed, episode_id);
  session_.reset(seed, episode_id, chooser.needsPlanner() ? CandidateSource::Planner : CandidateSource::Oracle);
  out.items_at_start = session_.itemsAtStart();
  std::vector<GraspAction> actions;
  while (!session_.done()) {
    // The session's candidates: the planner's, or one oracle removal per item in slot order
    // (oracleCandidates). -1: no candidate, the step that ends the episode.
    actions.clear();
    for (const Candidate& c : session_.candidates()) actions.push_back(c.action);
    session_.step(chooser.choose(session_.state(), actions, policy_rng));
  }
  out.candidates_per_step = session_.candidatesPerStep();
  // Why the bin was not cleared: what is left, and how much of it no gripper pose in the
  // approach cone can grasp at all, whatever is around it, and how much the crate alone
  // blocks (no grasp free even with every other item gone).
  out.items_left = static_cast<int>(session_.state().items.size());
  for (const ItemPose& pose : session_.state().items) {
    if (session_.planner().usableGrasps(pose).empty()) {
      ++out.items_left_without_grasp_pose;
      ++out.items_left_blocked_by_crate;
    } else if (!session_.planner().graspableAlone(pose)) {
      ++out.items_left_blocked_by_crate;
    }
  }
  out.record = session_.record(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return out;
}

namespace {

// A child's results travel through a pipe as plain fields (the child is a fork of this
// process, so the layout is the same on both ends).
struct WireRecord {
  std::int64_t index;
  int items_at_start, candidate_steps, items_left, items_left_without_grasp_pose, items_left_blocked_by_crate;
  EpisodeRecord record;
};
static_assert(std::is_trivially_copyable_v<WireRecord>, "WireRecord is sent as bytes");

bool writeAll(int fd, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

bool readAll(int fd, void* data, std::size_t size) {
  char* p = static_cast<char*>(data);
  while (size > 0) {
    const ssize_t n = ::read(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

[[noreturn]] void runChild(const RolloutSetup& setup, const RolloutPolicy& policy, std::uint64_t seed,
                           std::int64_t first_episode, int count, int stride, int offset, int fd) {
  try {
    EpisodeRunner runner(setup);
    for (int i = offset; i < count; i += stride) {
      const RolloutEpisode e = runner.run(policy, seed, first_episode + i);
      const WireRecord w{i, e.items_at_start, static_cast<int>(e.candidates_per_step.size()), e.items_left,
                         e.items_left_without_grasp_pose, e.items_left_blocked_by_crate, e.record};
      if (!writeAll(fd, &w, sizeof w) ||
          !writeAll(fd, e.candidates_per_step.data(), e.candidates_per_step.size() * sizeof(int)))
        ::_exit(3);
    }
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "rollout worker %d: %s\n", offset, ex.what());
    ::_exit(2);
  }
  ::_exit(0);
}

}  // namespace

std::vector<RolloutEpisode> runEpisodes(const RolloutSetup& setup, const RolloutPolicy& policy, std::uint64_t seed,
                                        std::int64_t first_episode, int count, int workers) {
  if (count < 0) throw std::invalid_argument("runEpisodes: negative episode count " + std::to_string(count));
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::min(workers, std::max(count, 1));
  std::vector<RolloutEpisode> results(static_cast<std::size_t>(count));
  if (workers == 1) {
    EpisodeRunner runner(setup);
    for (int i = 0; i < count; ++i) results[static_cast<std::size_t>(i)] = runner.run(policy, seed, first_episode + i);
    return results;
  }
  // ODE keeps its random generator (constraint order) and per-thread data in globals, so
  // parallel episodes run in forked processes, each with its own ODE.
  std::vector<pid_t> children;
  std::vector<int> fds;
  std::fflush(nullptr);
  for (int w = 0; w < workers; ++w) {
    int pipe_fds[2];
    if (::pipe(pipe_fds) != 0) throw std::runtime_error(std::string("runEpisodes: pipe: ") + std::strerror(errno));
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error(std::string("runEpisodes: fork: ") + std::strerror(errno));
    if (pid == 0) {
      ::close(pipe_fds[0]);
      runChild(setup, policy, seed, first_episode, count, workers, w, pipe_fds[1]);
    }
    ::close(pipe_fds[1]);
    children.push_back(pid);
    fds.push_back(pipe_fds[0]);
  }
  int received = 0;
  for (int fd : fds) {
    WireRecord w{};
    while (readAll(fd, &w, sizeof w)) {
      if (w.index < 0 || w.index >= count || w.candidate_steps < 0 || w.candidate_steps > 100000) break;
      RolloutEpisode& e = results[static_cast<std::size_t>(w.index)];
      e.record = w.record;
      e.items_at_start = w.items_at_start;
      e.items_left = w.items_left;
      e.items_left_without_grasp_pose = w.items_left_without_grasp_pose;
      e.items_left_blocked_by_crate = w.items_left_blocked_by_crate;
      e.candidates_per_step.resize(static_cast<std::size_t>(w.candidate_steps));
      if (!readAll(fd, e.candidates_per_step.data(), e.candidates_per_step.size() * sizeof(int))) break;
      ++received;
    }
    ::close(fd);
  }
  std::string failures;
  for (std::size_t w = 0; w < children.size(); ++w) {
    int status = 0;
    while (::waitpid(children[w], &status, 0) < 0 && errno == EINTR) {
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
      failures += " worker " + std::to_string(w) + (WIFSIGNALED(status) ? " killed by signal " + std::to_string(WTERMSIG(status))
                                                                        : " exited with " + std::to_string(WEXITSTATUS(status)));
  }
  if (!failures.empty() || received != count)
    throw std::runtime_error("runEpisodes: " + std::to_string(received) + " of " + std::to_string(count) +
                             " episodes came back;" + failures);
  return results;
}

}  // namespace deepbin
