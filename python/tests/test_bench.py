"""``bench python``'s script runs on a tiny workload and prints its JSON object, with the Python
and C++ rollouts agreeing on every episode (the timings themselves are not checked here)."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import SOURCE_DIR


def test_bench_python_prints_its_json():
    script = SOURCE_DIR / "python" / "benchmarks" / "bench_python.py"
    out = subprocess.run([sys.executable, str(script), "--episodes", "1", "--vector-steps", "3", "--depth-steps", "1"],
                         check=True, capture_output=True, text=True, timeout=600).stdout
    result = json.loads(out)
    assert result["benchmark"] == "python"
    assert [r["policy"] for r in result["python_vs_cpp"]] == ["greedy_highest", "highest"]
    for r in result["python_vs_cpp"]:
        assert r["same_steps"] and r["same_returns"] and r["steps"] > 0
        assert r["python_steps_per_s"] > 0 and r["cpp_steps_per_s"] > 0
    for n in (2, 4):
        assert result["vector"][f"async_{n}_envs"]["same_steps"] and result["vector"][f"async_{n}_envs"]["steps"] > 0
    assert 1.0 <= result["vector"]["lockstep_bound_2_envs"] <= 2.0
    assert 1.0 <= result["vector"]["lockstep_bound_4_envs_2_cores"] <= 2.0
    assert result["vector"]["independent_2_processes_speedup"] > 0
    assert set(result["depth"]["ms_per_depth_image"]) == {"64x64", "128x128", "224x224", "480x640"}
