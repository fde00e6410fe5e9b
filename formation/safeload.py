"""Defensive readers for files a user hands us: size limits, no pickle, one clear error message.

`read_npz(path)` and `read_json(path)` raise `UnreadableFile` (a ValueError) naming the file and
the reason: missing, a folder, too large, not a zip / truncated, a zip bomb (members that expand
beyond the limit), pickled object arrays (`numpy.load(..., allow_pickle=False)`), invalid JSON.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

MAX_NPZ_BYTES = 1 << 30
"""Largest .npz we read, on disk and expanded (checkpoints of long runs reach a few hundred MB)."""
MAX_WEIGHTS_BYTES = 64 << 20
"""Largest agent weights .npz (a full-profile follower is about 70 kB)."""
MAX_JSON_BYTES = 64 << 20
"""Largest JSON file we read (metrics.json, checkpoint state.json)."""


class UnreadableFile(ValueError):
    """A file cannot be used; the message starts with its path."""


def _checked_size(path: Path, limit: int, what: str) -> int:
    if not path.exists():
        raise UnreadableFile(f"{path}: no such file")
    if not path.is_file():
        raise UnreadableFile(f"{path}: not a file")
    size = path.stat().st_size
    if size > limit:
        raise UnreadableFile(f"{path}: {size} bytes, larger than the {limit}-byte limit for {what}")
    return size


def read_npz(path: str | Path, *, max_bytes: int = MAX_NPZ_BYTES) -> dict[str, np.ndarray]:
    """Every array of a numpy .npz file (no pickle), checked against `max_bytes` on disk and expanded."""
    path = Path(path)
    _checked_size(path, max_bytes, ".npz files")
    try:
        with zipfile.ZipFile(path) as archive:
            expanded = sum(info.file_size for info in archive.infolist())
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise UnreadableFile(f"{path}: not a numpy .npz archive or truncated ({error})") from None
    if expanded > max_bytes:
        raise UnreadableFile(f"{path}: expands to {expanded} bytes, larger than the {max_bytes}-byte limit for .npz files")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except ValueError as error:
        if "pickle" in str(error):
            raise UnreadableFile(f"{path}: holds pickled Python objects, which are never loaded") from None
        raise UnreadableFile(f"{path}: damaged .npz ({error})") from None
    except (zipfile.BadZipFile, OSError, EOFError, KeyError, TypeError, AttributeError) as error:
        raise UnreadableFile(f"{path}: damaged .npz ({type(error).__name__}: {error})") from None


def read_json(path: str | Path, *, max_bytes: int = MAX_JSON_BYTES) -> Any:
    """The content of a UTF-8 JSON file (NaN/Infinity refused), checked against `max_bytes`."""
    path = Path(path)
    _checked_size(path, max_bytes, "JSON files")

    def _no_constants(name: str) -> Any:
        raise ValueError(f"non-finite number {name}")

    try:
        return json.loads(path.read_bytes().decode("utf-8"), parse_constant=_no_constants)
    except UnicodeDecodeError as error:
        raise UnreadableFile(f"{path}: not UTF-8 text (byte {error.start})") from None
    except json.JSONDecodeError as error:
        raise UnreadableFile(f"{path}:{error.lineno}:{error.colno}: invalid JSON or truncated ({error.msg})") from None
    except (ValueError, RecursionError) as error:
        raise UnreadableFile(f"{path}: invalid JSON ({error})") from None
