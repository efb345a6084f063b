"""Where deepbin's files are: the shipped configs, and the grasp database cache file of a
catalog and config, named by the C++ side (``deepbin._core.graspdb_cache_file_name``, the
one definition the launcher uses too), so that Python and the C++ tools share one cache."""

from __future__ import annotations

import os
from pathlib import Path

try:
    from deepbin import _build_info
except ImportError:  # a source checkout without a build: no default cache folder
    _build_info = None

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
SHIPPED_CONFIGS = ("default", "seed_honest", "seed_code", "seed_reference")


def resolve_config(config: str | os.PathLike | None) -> Path | None:
    """A config argument as a file: None for every default, a shipped config's name
    (``"seed_code"``) or a path. Raises FileNotFoundError naming a path that is no file."""
    if config is None:
        return None
    text = os.fspath(config)
    if text in SHIPPED_CONFIGS and not Path(text).exists():
        path = CONFIG_DIR / f"{text}.toml"
    else:
        path = Path(text)
    if not path.is_file():
        raise FileNotFoundError(
            f"config file '{text}' does not exist or is not a file (give a TOML path or one of: "
            f"{', '.join(SHIPPED_CONFIGS)})")
    return path


def graspdb_dir() -> Path:
    """``$DEEPBIN_BUILD_DIR/graspdb`` when set (as the script), else the build's own folder."""
    build = os.environ.get("DEEPBIN_BUILD_DIR")
    if build:
        return Path(build) / "graspdb"
    if _build_info is not None:
        return Path(_build_info.GRASPDB_DIR)
    return Path.home() / ".cache" / "deepbin" / "graspdb"


def graspdb_cache_path(catalog: str | os.PathLike | None = None,
                       config: str | os.PathLike | None = None) -> Path:
    """The grasp database cache file of ``catalog`` (a mesh folder; None: the built-in catalog)
    and ``config`` (a file or a shipped config's name; None: every default), in
    :func:`graspdb_dir`: ``builtin.bin`` or ``<folder name>-<cksum of its real path>.bin``, with
    ``-config<cksum>`` when the config's [gripper], [grasps] and [catalog] tables differ from
    configs/default.toml's (``deepbin._core.graspdb_cache_file_name``)."""
    from deepbin import _core  # (here: the module is not needed to find the shipped configs)

    config_path = resolve_config(config)
    name = _core.graspdb_cache_file_name("" if catalog is None else os.fspath(catalog),
                                         "" if config_path is None else os.fspath(config_path),
                                         os.fspath(CONFIG_DIR / "default.toml"))
    return graspdb_dir() / name
