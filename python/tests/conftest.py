"""Shared fixtures of the Python tests: where the build and the sources are (ctest sets
DEEPBIN_BUILD_DIR and DEEPBIN_SOURCE_DIR), and small catalogs written into a temporary folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SOURCE_DIR = Path(os.environ.get("DEEPBIN_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BUILD_DIR = Path(os.environ.get("DEEPBIN_BUILD_DIR", SOURCE_DIR / "build"))

BOX_URDF = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base">
    <inertial><mass value="0.1"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="{x} {y} {z}"/></geometry></collision>
  </link>
</robot>
"""

# Three boxes of known size [m]: what the depth test's pile is made of.
BOXES = {"box_a": (0.04, 0.03, 0.02), "box_b": (0.03, 0.03, 0.05), "box_c": (0.045, 0.025, 0.03)}


def write_box_catalog(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, (x, y, z) in BOXES.items():
        (folder / f"{name}.urdf").write_text(BOX_URDF.format(name=name, x=x, y=y, z=z))
    return folder


@pytest.fixture(scope="session")
def box_catalog(tmp_path_factory) -> Path:
    return write_box_catalog(tmp_path_factory.mktemp("catalog") / "boxes")


@pytest.fixture(scope="session")
def apps_dir() -> Path:
    path = BUILD_DIR / "apps"
    assert (path / "deepbin_bench").exists(), f"no deepbin_bench in {path}: build first"
    return path
