"""The Python package finds the grasp database cache the C++ tools use: deepbin.paths names it
exactly as the deepbin script's graspdb_cache_path does (for the shipped configs, edited ones
and catalogs), with POSIX cksum's CRC, and shipped configs resolve by name."""

from __future__ import annotations

import subprocess

import pytest

from conftest import SOURCE_DIR
from deepbin import paths


def script_cache_path(catalog: str, config: str, build: str) -> str:
    # The script's two functions only, as tests/apps/graspdb_cache_name_test.sh takes them.
    program = (f'ROOT="{SOURCE_DIR}"; BUILD="{build}"; '
               f'eval "$(sed -n \'/^grasp_tables() {{/,/^}}/p;/^graspdb_cache_path() {{/,/^}}/p\' "{SOURCE_DIR}/deepbin")"; '
               'graspdb_cache_path "$1" "$2"')
    return subprocess.run(["bash", "-c", program, "_", catalog, config], check=True, capture_output=True,
                          text=True).stdout.strip()


@pytest.mark.parametrize("data", [b"", b"a", b"hello world\n", bytes(range(256)) * 5])
def test_cksum_is_posix_cksum(data):
    out = subprocess.run(["cksum"], input=data, capture_output=True, check=True).stdout.split()[0]
    assert paths.cksum(data) == int(out)


def test_cache_names_match_the_script(tmp_path, monkeypatch, box_catalog):
    build = tmp_path / "build"
    monkeypatch.setenv("DEEPBIN_BUILD_DIR", str(build))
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
            expected = script_cache_path(catalog, config, str(build))
            got = paths.graspdb_cache_path(catalog or None, config or None)
            assert str(got) == expected, (catalog, config)
            names.add(expected)
    assert str(build / "graspdb" / "builtin.bin") in names
    assert len(names) > 4  # the grasp tables and catalogs tell the caches apart


def test_shipped_configs_resolve_by_name():
    for name in paths.SHIPPED_CONFIGS:
        resolved = paths.resolve_config(name)
        assert resolved.read_text() == (SOURCE_DIR / "configs" / f"{name}.toml").read_text()
    assert paths.resolve_config(None) is None
