"""deepbin.lcmtypes (lcm-gen --python at build time) decode a run recorded by ``./deepbin eval``
(lcm-logger's run.lcmlog) with the ``lcm`` module: every event of the log (but LCM's own
self-test) is one of the run's channels and decodes; the states, actions and step results tell the episodes that summary.json
reports."""

from __future__ import annotations

import json
import os
import subprocess
from collections import Counter

import lcm
import pytest

from conftest import BUILD_DIR, SOURCE_DIR
from deepbin import lcmtypes
from deepbin.envs import BinPickingEnv

EPISODES = 2


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "highest"
    env = dict(os.environ, DEEPBIN_SKIP_BUILD="1", DEEPBIN_BUILD_DIR=str(BUILD_DIR))
    subprocess.run([str(SOURCE_DIR / "deepbin"), "eval", "--policy", "highest", "--episodes", str(EPISODES),
                    "--seed", "1", "--workers", "1", "--out", str(out)],
                   env=env, check=True, stdout=subprocess.DEVNULL, timeout=600)
    return out


def test_recorded_run_decodes(recorded_run):
    summary = json.loads((recorded_run / "summary.json").read_text())
    counts = Counter()
    states, results = {}, {}
    for event in lcm.EventLog(str(recorded_run / "run.lcmlog"), "r"):
        if event.channel == "LCM_SELF_TEST":  # LCM's own udpm start-up message
            continue
        if event.channel == "DEEPBIN_LOGGER_PROBE":  # the launcher's check that lcm-logger records (text)
            continue
        assert event.channel in lcmtypes.CHANNEL_TYPES, event.channel
        message = lcmtypes.CHANNEL_TYPES[event.channel].decode(event.data)  # checks the type's fingerprint
        counts[event.channel] += 1
        if isinstance(message, lcmtypes.pile_state_t):
            assert message.num_items == len(message.items) <= 10
            for item in message.items:
                assert -0.1 <= item.position_m[2] <= 0.25
                assert abs(sum(q * q for q in item.orientation_wxyz) - 1.0) < 1e-6
            states[(message.episode_id, message.step_index)] = message  # re-sends are the same message
        elif isinstance(message, lcmtypes.step_result_t):
            assert message.num_removed == len(message.removed_ids)
            assert message.num_fell_out == len(message.fell_out_ids)
            results[(message.episode_id, message.step_index)] = message
    assert counts["DEEPBIN_PILE_STATE"] > 0 and counts["DEEPBIN_ACTION"] > 0 and counts["DEEPBIN_STEP_RESULT"] > 0
    assert {episode for episode, _ in results} == set(range(EPISODES))
    for episode in range(EPISODES):
        at_start = states[(episode, 0)].num_items
        assert 0 < at_start <= 10
        steps = sorted(step for e, step in results if e == episode)
        assert steps == list(range(len(steps)))  # every step's result was recorded
        last = results[(episode, steps[-1])]
        assert last.episode_done
        if last.termination == lcmtypes.step_result_t.CRATE_EMPTY:
            gone = sum(results[(episode, step)].num_removed + results[(episode, step)].num_fell_out for step in steps)
            assert gone == at_start
    removed = sum(r.num_removed for r in results.values())
    fell_out = sum(r.num_fell_out for r in results.values())
    assert removed == round(summary["removed_per_episode"] * EPISODES)
    assert fell_out == round(summary["fell_out_per_episode"] * EPISODES)
    assert sum(r.episode_done for r in results.values()) == EPISODES
    # The messages name the catalog the Python env uses (the same built-in catalog).
    env = BinPickingEnv(action_set="oracle")
    catalog_hash = int(env.simulator.catalog_hash, 16)
    env.close()
    assert all(s.catalog_hash % 2**64 == catalog_hash for s in states.values())
