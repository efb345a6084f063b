"""The example examples/python/clear_bin.py runs (2 episodes per policy) and prints the mean
returns and clearances of greedy_highest and random; greedy_highest's are the C++ rollouts' of
the same episodes."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from conftest import SOURCE_DIR
from deepbin.envs import BinPickingEnv


def test_example_prints_mean_returns_and_clearance():
    script = SOURCE_DIR / "examples" / "python" / "clear_bin.py"
    out = subprocess.run([sys.executable, str(script), "--episodes", "2", "--seed", "1"], check=True,
                         capture_output=True, text=True, env=dict(os.environ), timeout=600).stdout
    lines = out.strip().splitlines()
    assert lines[0].startswith("greedy_highest") and "mean return" in lines[0] and "mean clearance" in lines[0]
    assert lines[1].startswith("random")
    results = json.loads(lines[-1])
    assert set(results) == {"greedy_highest", "random"}
    for r in results.values():
        assert r["episodes"] == 2 and 0.0 <= r["mean_clearance"] <= 1.0
    env = BinPickingEnv()
    cpp = env.simulator.run_episodes("greedy_highest", 1, 0, 2)  # episodes 0 and 1 of seed 1, as the example
    env.close()
    assert results["greedy_highest"]["mean_return"] == float(np.mean([e["discounted_return"] for e in cpp]))
    assert results["greedy_highest"]["mean_clearance"] == float(np.mean([e["clearance"] for e in cpp]))


def test_example_refuses_bad_arguments():
    script = SOURCE_DIR / "examples" / "python" / "clear_bin.py"
    run = subprocess.run([sys.executable, str(script), "--episodes", "0"], capture_output=True, text=True)
    assert run.returncode == 2 and "--episodes must be >= 1" in run.stderr
