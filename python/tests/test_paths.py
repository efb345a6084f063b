"""The Python package finds the grasp database cache the C++ tools use: deepbin.paths names it
with the C++ definition (deepbin._core.graspdb_cache_file_name), so its path equals what the
launcher prints (``build/apps/deepbin graspdb-path``, which the deepbin script uses) for the
shipped configs, edited ones and catalogs; the same config gives the same name, other grasp
tables other names; shipped configs resolve by name."""

from __future__ import annotations

import subprocess

import pytest

from conftest import SOURCE_DIR
from deepbin import paths


def launcher_cache_path(apps_dir, catalog: str, config: str) -> str:
    args = [str(apps_dir / "deepbin"), "graspdb-path"]
    if catalog:
        args += ["--catalog", catalog]
    if config:
        args += ["--config", config]
    return subprocess.run(args, check=True, capture_output=True, text=True).stdout.strip()


def test_cache_paths_equal_the_launchers(tmp_path, monkeypatch, box_catalog, apps_dir):
    monkeypatch.setenv("DEEPBIN_BUILD_DIR", str(apps_dir.parent))  # the launcher's own build folder
    default = (SOURCE_DIR / "configs" / "default.toml").read_text()
    edited = {
        "learner_only.toml": default.replace("batch_size = 50", "batch_size = 64"),
        "gripper.toml": "[gripper]\nmax_opening_m = 0.04   # narrower\n\n[sim]\nitems_per_episode = 5\n",
        "quality.toml": "  [grasps.quality]  # indented\n\tcone_facets = 6\n# comment\n\n",
        "crlf.toml": "[catalog]\r\nscale = 0.5\r\n",
    }
    configs = [""] + [str(SOURCE_DIR / "configs" / f"{name}.toml") for name in paths.SHIPPED_CONFIGS]
    for name, text in edited.items():
        (tmp_path / name).write_text(text)
        configs.append(str(tmp_path / name))
    names = set()
    for catalog in ["", str(box_catalog), str(box_catalog) + "/"]:
        for config in configs:
            expected = launcher_cache_path(apps_dir, catalog, config)
            got = paths.graspdb_cache_path(catalog or None, config or None)
            assert str(got) == expected, (catalog, config)
            names.add(expected)
    assert str(apps_dir.parent / "graspdb" / "builtin.bin") in names
    assert len(names) > 4  # the grasp tables and catalogs tell the caches apart


def test_same_tables_same_name_other_tables_other_name(tmp_path, monkeypatch):
    monkeypatch.setenv("DEEPBIN_BUILD_DIR", str(tmp_path / "build"))
    (tmp_path / "a.toml").write_text("[gripper]\nmax_opening_m = 0.04\n")
    (tmp_path / "a_again.toml").write_text("[gripper]   # the jaws\nmax_opening_m  =  0.04  # same\n[learner]\nbatch_size = 8\n")
    (tmp_path / "b.toml").write_text("[gripper]\nmax_opening_m = 0.045\n")
    (tmp_path / "learner.toml").write_text("[learner]\nbatch_size = 8\n")
    a = paths.graspdb_cache_path(None, tmp_path / "a.toml")
    assert a.parent == tmp_path / "build" / "graspdb"
    assert a.name.startswith("builtin-config")
    assert paths.graspdb_cache_path(None, tmp_path / "a_again.toml") == a
    assert paths.graspdb_cache_path(None, tmp_path / "b.toml") != a
    assert paths.graspdb_cache_path(None, tmp_path / "learner.toml").name == "builtin.bin"
    assert paths.graspdb_cache_path(None, "default").name == "builtin.bin"  # a shipped config by name


def test_unreadable_catalog_is_an_error_naming_it(tmp_path):
    with pytest.raises(RuntimeError, match="no such folder"):
        paths.graspdb_cache_path(tmp_path / "no such folder")


def test_shipped_configs_resolve_by_name():
    for name in paths.SHIPPED_CONFIGS:
        resolved = paths.resolve_config(name)
        assert resolved.read_text() == (SOURCE_DIR / "configs" / f"{name}.toml").read_text()
    assert paths.resolve_config(None) is None
