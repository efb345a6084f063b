"""Processes survive hostile traffic (issue 27): a real evaluation over LCM (build/apps/deepbin
eval: lcm-logger, deepbin_planner, deepbin_sim, deepbin_agent) runs while hostile_traffic.py,
a client written with PyPI's ``lcm``, publishes on the evaluation's own URL crafted
well-formed messages of every type (the issue's pile state with an item at x = 1e250 m among
them), lying counts, stale and unknown episode and worker ids, duplicated and reordered copies
of real messages, flipped bytes and random bytes; it must end with exactly the numbers of a
clean evaluation with the same seed (summary.json's results, episodes.csv's rows but their
wall time), every process alive to the end (the launcher reports none killed or exited early;
each wrote its exit stats, which a process killed by a signal does not), and the processes
must have seen and rejected the traffic.

Both kinds of failure it found are fixed and stay covered here: the 1e250 state (and a
flipped exponent byte in a copied pile state, by chance) killed deepbin_planner with SIGSEGV
in FCL until validation bounded positions to the crate's workspace and the collision checker
refused unbounded boxes; and candidates for the live worker at far-future episode ids (valid
otherwise) pushed the live step's candidates out of deepbin_agent's 8 kept sets (the lowest
was evicted first), so the agent waited, "restarted" the worker and discarded its episode:
other numbers (now the farthest-ahead sets are dropped first). hostile_eval(...,
extreme_state=False) (the publisher's --no-extreme-state) leaves the extreme states out."""

from __future__ import annotations

import csv
import io
import json

from conftest import BUILD_DIR
from hostile_traffic import hostile_eval, isolated_url

POLICY = "greedy_highest"
EPISODES = 12
SEED = 4
ITEMS: list[str] = []  # the default pile (10 items)
RATE = 300.0  # hostile messages per second, all channels together
TIMEOUT_S = 300.0

# summary.json: what the episodes were (not timings, URLs, health or counts of re-sends).
SUMMARY_RESULTS = ["policy", "episodes", "gamma", "mean_return", "ci95", "sd_return", "mean_undiscounted",
                   "removed_per_episode", "extraneous_per_episode", "grasp_attempts", "grasp_attempts_per_episode",
                   "steps", "mean_clearance", "ci95_clearance", "sd_clearance", "cleared_fraction",
                   "grasp_successes", "grasp_success_rate", "actions", "actions_per_episode", "action_efficiency",
                   "pushes", "pushes_per_episode", "fell_out_per_episode", "robot_time_s", "picks_per_hour", "seed",
                   "catalog_hash", "terminations", "steps_total", "attempts_total"]
CHILDREN = ["agent", "sim", "planner"]  # their exit stats: <name>.stats.json beside <name>.log
KINDS = ["crafted", "crafted_lying_count", "duplicate", "reordered", "flipped", "truncated", "extended",
         "random_bytes", "extreme_state"]


def episode_rows(eval_dir):
    """episodes.csv without its wall_s column."""
    rows = list(csv.DictReader(io.StringIO((eval_dir / "episodes.csv").read_text())))
    for row in rows:
        del row["wall_s"]
    return rows


def children_lost(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines()
            if "killed by signal" in line or "while it should have been running" in line]


def test_hostile_traffic_changes_nothing_and_kills_nothing(tmp_path):
    clean = hostile_eval(BUILD_DIR, tmp_path / "clean", isolated_url(0), POLICY, EPISODES, SEED, "exact", 0.0,
                         False, TIMEOUT_S, ITEMS)
    assert clean["code"] == 0, clean["stderr"]
    assert clean["episodes"] == EPISODES

    hostile = hostile_eval(BUILD_DIR, tmp_path / "hostile", isolated_url(1), POLICY, EPISODES, SEED, "exact", RATE,
                           True, TIMEOUT_S, ITEMS)
    # Every process alive to the end: the launcher stops the run when a child dies or exits.
    assert not children_lost(hostile["stderr"]), hostile["stderr"]
    assert hostile["code"] == 0, hostile["stderr"]
    for child in CHILDREN:
        stats = hostile["dir"] / f"{child}.stats.json"
        assert stats.exists(), f"{child} wrote no exit stats (killed?): {hostile['stderr']}"

    # The same numbers as the clean run.
    clean_summary = json.loads((clean["dir"] / "summary.json").read_text())
    hostile_summary = json.loads((hostile["dir"] / "summary.json").read_text())
    for key in SUMMARY_RESULTS:
        assert hostile_summary[key] == clean_summary[key], key
    clean_rows = episode_rows(clean["dir"])
    assert len(clean_rows) == EPISODES
    assert episode_rows(hostile["dir"]) == clean_rows

    # The traffic was there: every kind on every channel, beside real traffic overheard.
    sent = hostile["publisher"]
    assert sent["catalog_hash_seen"] and sent["real_workers"], sent
    for kind in KINDS:
        assert sent["sent"].get(kind, 0) > 0, (kind, sent)
    for channel in ["DEEPBIN_PILE_STATE", "DEEPBIN_CANDIDATES", "DEEPBIN_ACTION", "DEEPBIN_STEP_RESULT",
                    "DEEPBIN_SIM_INFO"]:
        assert sent["per_channel"].get(channel, 0) >= 20, (channel, sent)
        assert sent["real_received"].get(channel, 0) > 0, (channel, sent)
    assert sent["sent_total"] >= 0.2 * RATE * sent["seconds"], sent  # (a loaded machine slows the client)

    # ... and the processes saw it: each rejected or ignored some of it, the clean run nothing.
    assert hostile_summary["malformed_messages"] > 0, hostile_summary
    assert clean_summary["malformed_messages"] == 0, clean_summary
    for child in ["sim", "planner"]:
        counts = json.loads((hostile["dir"] / f"{child}.stats.json").read_text()).get("counts", {})
        turned_away = sum(n for name, n in counts.items() if "rejected" in name or "ignored" in name)
        assert turned_away > 0, (child, counts)
