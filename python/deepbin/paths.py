"""Where deepbin's files are: the shipped configs, and the grasp database cache file of a
catalog and config, named exactly as the ``deepbin`` script names it (``graspdb_cache_path``),
so that Python and the C++ tools share one cache."""

from __future__ import annotations

import os
import re
from pathlib import Path

try:
    from deepbin import _build_info
except ImportError:  # a source checkout without a build: no default cache folder
    _build_info = None

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
SHIPPED_CONFIGS = ("default", "seed_honest", "seed_code", "seed_reference")


def _cksum_table() -> list[int]:
    table = []
    for i in range(256):
        crc = i << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7) if crc & 0x80000000 else (crc << 1)
            crc &= 0xFFFFFFFF
        table.append(crc)
    return table


_CKSUM_TABLE = _cksum_table()


def cksum(data: bytes) -> int:
    """POSIX ``cksum``'s CRC of ``data`` (CRC-32, polynomial 0x04C11DB7, the length appended)."""
    crc = 0
    for byte in data:
        crc = ((crc << 8) & 0xFFFFFFFF) ^ _CKSUM_TABLE[((crc >> 24) ^ byte) & 0xFF]
    length = len(data)
    while length:
        crc = ((crc << 8) & 0xFFFFFFFF) ^ _CKSUM_TABLE[((crc >> 24) ^ (length & 0xFF)) & 0xFF]
        length >>= 8
    return ~crc & 0xFFFFFFFF


_SPACE = "[ \t\n\v\f\r]"  # awk's [[:space:]]
_GRASP_TABLES = re.compile(r"\[(gripper|grasps|grasps\.quality|catalog)\]")


def grasp_tables(config_text: str) -> str:
    """The ``key = value`` lines (comments and blanks dropped, spaces collapsed) of the tables
    the grasp database depends on: the script's ``grasp_tables`` awk program, line for line."""
    table = ""
    lines = []
    for line in config_text.split("\n"):
        if re.match(f"^{_SPACE}*\\[", line):
            table = re.sub(f"{_SPACE}|#.*", "", line)
            continue
        if _GRASP_TABLES.fullmatch(table) and not re.match(f"^{_SPACE}*(#|$)", line):
            line = re.sub(f"{_SPACE}*#.*", "", line, count=1)
            lines.append(re.sub(f"{_SPACE}+", " ", line))
    return "\n".join(lines)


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
    and ``config`` (a file; None: every default): ``builtin.bin`` or
    ``<folder name>-<cksum of its real path>.bin``, with ``-config<cksum>`` when the config's
    [gripper], [grasps] and [catalog] tables differ from configs/default.toml's."""
    if catalog is None or os.fspath(catalog) == "":
        name = "builtin"
    else:
        text = os.fspath(catalog)
        real = os.path.realpath(text)
        name = f"{os.path.basename(text.rstrip('/')) or '/'}-{cksum((real + chr(10)).encode())}"
    config_path = resolve_config(config)
    if config_path is not None:
        # Bytes as they are (read_text would turn CR LF into LF; awk keeps the CR).
        tables = grasp_tables(config_path.read_bytes().decode("utf-8", errors="replace"))
        defaults = grasp_tables((CONFIG_DIR / "default.toml").read_bytes().decode("utf-8"))
        if tables and tables != defaults:
            name += f"-config{cksum(tables.encode())}"
    return graspdb_dir() / f"{name}.bin"
