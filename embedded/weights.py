"""The versioned JSON weights file: load, validate, checksum, atomic dump (docs/weights-format.md).

A weights document is a plain dict (what `json` gives). `dump` validates it, fills `checksum`
(sha256 of the canonical JSON of every other key) and writes it atomically; `load` reads and
validates a file and raises `WeightsError` with one clear message on the first problem found.
No pickle, no eval: the reader is `json` with strict hooks.
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import os
import tempfile
from typing import Any, Dict, List, Optional

from embedded.policy import TARGETS
from embedded.tiling import KINDS

FORMAT = "formation-weights"
"""Value of the `format` key."""
VERSION = 2
"""The only format version this module reads and writes (2: estimator v2, `estimator.aperture_rad`)."""
MAX_FILE_BYTES = 16 * 1024 * 1024
"""Files larger than this are refused before reading."""
PROFILES = {"full": (9, 9, 49), "embedded": (5, 5, 9)}
"""profile -> (distance tiles, angle tiles, actions)."""
MAX_STEPS_PER_S = 1000
"""Largest e-puck wheel speed command (steps/s)."""

TOP_KEYS = (
    "format",
    "version",
    "profile",
    "state_tiling",
    "actions",
    "theta",
    "w",
    "hyper",
    "control_period_s",
    "estimator",
    "reward",
    "calibration",
    "provenance",
    "checksum",
)
"""Every top-level key of a version-2 file (all required, no others)."""
HYPER_KEYS = ("alpha", "eta", "lambda", "gamma", "epsilon", "target")
ESTIMATOR_KEYS = ("body_radius_m", "bearings_rad", "range_m", "aperture_rad", "optimal_distance_m", "use")
REWARD_KEYS = ("distance_weight_per_m", "angle_weight_per_rad", "lost_penalty")
PROVENANCE_KEYS = ("scenario_sha256", "steps", "seed", "follower", "created")
"""Required provenance keys; provenance may carry extra keys, kept verbatim."""


class WeightsError(ValueError):
    """A weights file or document is unusable; the message says why, in one line."""


# -- canonical form and checksum ------------------------------------------------------------------
def plain(value: Any) -> Any:
    """A JSON-ready copy: tuples -> lists, numeric scalars (numpy too) -> int / float."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    if hasattr(value, "tolist"):
        return plain(value.tolist())
    raise WeightsError("cannot store a %s in a weights file" % type(value).__name__)


def canonical_bytes(doc: Dict[str, Any]) -> bytes:
    """UTF-8 canonical JSON of every key except `checksum` (sorted keys, compact separators)."""
    body = {k: v for k, v in doc.items() if k != "checksum"}
    try:
        text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    except ValueError:
        raise WeightsError("non-finite number (NaN or infinity) in the weights") from None
    return text.encode("utf-8")


def checksum(doc: Dict[str, Any]) -> str:
    """Lower-case hex sha256 of `canonical_bytes(doc)`."""
    return hashlib.sha256(canonical_bytes(doc)).hexdigest()


# -- validation -----------------------------------------------------------------------------------
def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _section(doc: Dict[str, Any], key: str, keys: tuple, extra_ok: bool = False) -> Dict[str, Any]:
    value = doc[key]
    if not isinstance(value, dict):
        raise WeightsError("%s must be an object" % key)
    missing = [k for k in keys if k not in value]
    if missing:
        raise WeightsError("%s is missing %s" % (key, ", ".join(missing)))
    unknown = sorted(k for k in value if k not in keys)
    if unknown and not extra_ok:
        raise WeightsError("%s has unknown keys %s" % (key, ", ".join(unknown)))
    return value


def _number(value: Any, where: str, low: float = -math.inf, high: float = math.inf) -> float:
    if not _is_number(value):
        raise WeightsError("%s must be a number, got %r" % (where, value))
    if not math.isfinite(value):
        raise WeightsError("non-finite number in %s" % where)
    if not low <= value <= high:
        raise WeightsError("%s = %r outside [%r, %r]" % (where, value, low, high))
    return float(value)


def _integer(value: Any, where: str, low: int, high: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise WeightsError("%s must be an integer, got %r" % (where, value))
    if not low <= value <= high:
        raise WeightsError("%s = %r outside [%d, %d]" % (where, value, low, high))
    return value


def _numbers(value: Any, where: str, length: int) -> List[float]:
    if not isinstance(value, list):
        raise WeightsError("%s must be a list" % where)
    if len(value) != length:
        raise WeightsError("%s has %d entries, expected %d" % (where, len(value), length))
    for i, x in enumerate(value):
        if not _is_number(x):
            raise WeightsError("%s[%d] must be a number, got %r" % (where, i, x))
        if not math.isfinite(x):
            raise WeightsError("non-finite number in %s[%d]" % (where, i))
    return value


def _tiling(spec: Any, where: str, n: int) -> None:
    if not isinstance(spec, dict):
        raise WeightsError("%s must be an object" % where)
    kind = spec.get("kind")
    if kind not in KINDS:
        raise WeightsError("%s.kind must be one of %s, got %r" % (where, ", ".join(KINDS), kind))
    keys = ("kind", "n", "inner_edges") + (
        ("low", "high") if kind == "uniform" else ("center", "half_range", "finest_width")
    )
    _section({where: spec}, where, keys)
    if spec["n"] != n or isinstance(spec["n"], bool):
        raise WeightsError("%s.n = %r, the profile needs %d tiles" % (where, spec["n"], n))
    edges = _numbers(spec["inner_edges"], where + ".inner_edges", n - 1)
    if any(b <= a for a, b in zip(edges, edges[1:])):
        raise WeightsError("%s.inner_edges must strictly increase" % where)
    if kind == "uniform":
        low = _number(spec["low"], where + ".low")
        high = _number(spec["high"], where + ".high")
        if not high > low:
            raise WeightsError("%s needs low < high" % where)
        width = (high - low) / n
        for i, edge in enumerate(edges, start=1):
            if abs(edge - (low + i * width)) > 1e-9 * max(1.0, abs(high) + abs(low)):
                raise WeightsError("%s.inner_edges[%d] is not low + %d * width" % (where, i - 1, i))
    else:
        c = _number(spec["center"], where + ".center")
        r = _number(spec["half_range"], where + ".half_range", 0.0)
        _number(spec["finest_width"], where + ".finest_width", 0.0)
        if edges and not (c - r < edges[0] and edges[-1] < c + r):
            raise WeightsError("%s.inner_edges must lie inside center +- half_range" % where)


def validate(doc: Any, *, expect_profile: Optional[str] = None, check_sum: bool = True) -> Dict[str, Any]:
    """Check a weights document; returns it unchanged or raises `WeightsError` (first problem)."""
    if not isinstance(doc, dict):
        raise WeightsError("top level must be a JSON object")
    if doc.get("format") != FORMAT:
        raise WeightsError("format must be %r, got %r" % (FORMAT, doc.get("format")))
    if doc.get("version") != VERSION or isinstance(doc.get("version"), bool):
        raise WeightsError("unsupported version %r (this runtime reads version %d)" % (doc.get("version"), VERSION))
    keys = TOP_KEYS if check_sum else TOP_KEYS[:-1]
    missing = [k for k in keys if k not in doc]
    if missing:
        raise WeightsError("missing keys %s" % ", ".join(missing))
    unknown = sorted(k for k in doc if k not in TOP_KEYS)
    if unknown:
        raise WeightsError("unknown keys %s" % ", ".join(unknown))
    if check_sum:
        expected = checksum(doc)
        if doc["checksum"] != expected:
            raise WeightsError("checksum mismatch (file %r, content %r): the file was altered or damaged" % (doc["checksum"], expected))
    profile = doc["profile"]
    if profile not in PROFILES:
        raise WeightsError("unknown profile %r (known: %s)" % (profile, ", ".join(sorted(PROFILES))))
    if expect_profile is not None and profile != expect_profile:
        raise WeightsError("profile is %r, expected %r" % (profile, expect_profile))
    n_dist, n_ang, n_actions = PROFILES[profile]

    tilings = _section(doc, "state_tiling", ("distance", "angle"))
    _tiling(tilings["distance"], "state_tiling.distance", n_dist)
    _tiling(tilings["angle"], "state_tiling.angle", n_ang)

    actions = _section(doc, "actions", ("n_left", "n_right", "steps_per_s", "m_per_s"))
    n_left = _integer(actions["n_left"], "actions.n_left", 1, n_actions)
    n_right = _integer(actions["n_right"], "actions.n_right", 1, n_actions)
    if n_left * n_right != n_actions:
        raise WeightsError("actions.n_left * n_right = %d, the profile needs %d" % (n_left * n_right, n_actions))
    for key in ("steps_per_s", "m_per_s"):
        table = actions[key]
        if not isinstance(table, list) or len(table) != n_actions:
            raise WeightsError("actions.%s must list %d [left, right] pairs" % (key, n_actions))
        for a, pair in enumerate(table):
            where = "actions.%s[%d]" % (key, a)
            _numbers(pair, where, 2)
            if key == "steps_per_s":
                for x in pair:
                    _integer(x, where, -MAX_STEPS_PER_S, MAX_STEPS_PER_S)

    n_features = n_dist * n_ang * n_actions
    _numbers(doc["theta"], "theta", n_features)
    _numbers(doc["w"], "w", n_features)

    hyper = _section(doc, "hyper", HYPER_KEYS)
    _number(hyper["alpha"], "hyper.alpha", 0.0)
    _number(hyper["eta"], "hyper.eta", 0.0)
    for key in ("lambda", "gamma", "epsilon"):
        _number(hyper[key], "hyper." + key, 0.0, 1.0)
    if hyper["target"] not in TARGETS:
        raise WeightsError("hyper.target must be one of %s, got %r" % (", ".join(TARGETS), hyper["target"]))
    _number(doc["control_period_s"], "control_period_s", 1e-6, 60.0)

    est = _section(doc, "estimator", ESTIMATOR_KEYS)
    _number(est["body_radius_m"], "estimator.body_radius_m", 0.0)
    _numbers(est["bearings_rad"], "estimator.bearings_rad", 8)
    range_m = _number(est["range_m"], "estimator.range_m", 1e-9)
    aperture = _number(est["aperture_rad"], "estimator.aperture_rad", 0.0, math.pi)
    if not 0.0 < aperture < math.pi:
        raise WeightsError("estimator.aperture_rad must lie in (0, pi), got %r" % aperture)
    _number(est["optimal_distance_m"], "estimator.optimal_distance_m", 0.0)
    use = est["use"]
    if not isinstance(use, list) or not use:
        raise WeightsError("estimator.use must be a non-empty list of sensor indices")
    for k in use:
        _integer(k, "estimator.use", 0, 7)
    if len(set(use)) != len(use):
        raise WeightsError("estimator.use lists a sensor twice")

    rew = _section(doc, "reward", REWARD_KEYS)
    for key in REWARD_KEYS:
        _number(rew[key], "reward." + key, 0.0)

    cal = _section(doc, "calibration", ("distance_m", "intensity"))
    if not isinstance(cal["distance_m"], list) or len(cal["distance_m"]) < 2:
        raise WeightsError("calibration.distance_m must list at least 2 distances")
    dist = _numbers(cal["distance_m"], "calibration.distance_m", len(cal["distance_m"]))
    inten = _numbers(cal["intensity"], "calibration.intensity", len(dist))
    if dist[0] < 0.0 or any(b <= a for a, b in zip(dist, dist[1:])):
        raise WeightsError("calibration.distance_m must be >= 0 and strictly increasing")
    if inten[-1] < 0.0 or inten[0] > 4095 or any(b >= a for a, b in zip(inten, inten[1:])):
        raise WeightsError("calibration.intensity must lie in [0, 4095] and strictly decrease")
    if dist[-1] > range_m * (1.0 + 1e-12):
        raise WeightsError("calibration reaches %r m, beyond estimator.range_m %r" % (dist[-1], range_m))

    prov = _section(doc, "provenance", PROVENANCE_KEYS, extra_ok=True)
    if not isinstance(prov["scenario_sha256"], str) or not isinstance(prov["created"], str):
        raise WeightsError("provenance.scenario_sha256 and provenance.created must be strings")
    _integer(prov["steps"], "provenance.steps", 0, 2**62)
    if prov["seed"] is not None:
        _integer(prov["seed"], "provenance.seed", -(2**63), 2**64)
    _integer(prov["follower"], "provenance.follower", 1, 10**6)
    return doc


# -- reading --------------------------------------------------------------------------------------
def _strict_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise WeightsError("non-finite number %s" % text)
    return value


def _reject_constant(name: str) -> float:
    raise WeightsError("non-finite number %s" % name)


def _no_duplicates(pairs: list) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise WeightsError("duplicate key %r" % key)
        out[key] = value
    return out


def loads(data: bytes, *, expect_profile: Optional[str] = None) -> Dict[str, Any]:
    """Parse and validate the bytes of a weights file."""
    if len(data) > MAX_FILE_BYTES:
        raise WeightsError("file too large (%d bytes > %d)" % (len(data), MAX_FILE_BYTES))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise WeightsError("not UTF-8 text (%s)" % error.reason) from None
    try:
        doc = json.loads(
            text, parse_float=_strict_float, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates
        )
    except WeightsError:
        raise
    except json.JSONDecodeError as error:
        raise WeightsError("not JSON or truncated (%s at line %d column %d)" % (error.msg, error.lineno, error.colno)) from None
    except ValueError as error:
        raise WeightsError("not a weights file (%s)" % error) from None
    except RecursionError:
        raise WeightsError("not a weights file (nested too deeply)") from None
    return validate(doc, expect_profile=expect_profile)


def load(path: str, *, expect_profile: Optional[str] = None) -> Dict[str, Any]:
    """Read and validate a weights file; `WeightsError("<path>: <reason>")` on any problem."""
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise WeightsError("file too large (%d bytes > %d)" % (size, MAX_FILE_BYTES))
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
        return loads(data, expect_profile=expect_profile)
    except WeightsError as error:
        raise WeightsError("%s: %s" % (path, error)) from None
    except OSError as error:
        raise WeightsError("%s: cannot read (%s)" % (path, error.strerror or error)) from None


# -- writing --------------------------------------------------------------------------------------
def seal(doc: Dict[str, Any]) -> Dict[str, Any]:
    """A validated plain copy of `doc` with `checksum` filled in."""
    body = plain({k: v for k, v in doc.items() if k != "checksum"})
    validate(body, check_sum=False)
    body["checksum"] = checksum(body)
    return body


def dump(doc: Dict[str, Any], path: str) -> Dict[str, Any]:
    """Validate, checksum and write `doc` atomically (temp file + fsync + os.replace). Returns it sealed."""
    sealed = seal(doc)
    data = (json.dumps(sealed, sort_keys=True, indent=1, ensure_ascii=True, allow_nan=False) + "\n").encode("utf-8")
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    try:
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return sealed
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)
    return sealed
