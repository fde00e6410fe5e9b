"""Weights file: exact round trip, atomic write, and one clear error per kind of bad file."""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import random
import struct
from pathlib import Path
from typing import Any, Callable

import pytest

from embedded import weights
from embedded.document import action_table, default_document
from embedded.weights import WeightsError


def _random_finite_doubles(rng: random.Random, n: int) -> list[float]:
    out = []
    while len(out) < n:
        (x,) = struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))
        if math.isfinite(x):
            out.append(x)
    return out


@pytest.fixture(params=["full", "embedded"])
def doc(request: pytest.FixtureRequest) -> dict[str, Any]:
    rng = random.Random(7)
    d = default_document(request.param)
    n = len(d["theta"])
    return default_document(request.param, theta=_random_finite_doubles(rng, n), w=_random_finite_doubles(rng, n))


def _write_raw(path: Path, doc: dict[str, Any], reseal: bool = True) -> None:
    doc = copy.deepcopy(doc)
    if reseal:
        doc["checksum"] = weights.checksum(doc)
    path.write_text(json.dumps(doc), encoding="utf-8")


def test_round_trip_is_bit_exact(doc: dict[str, Any], tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    sealed = weights.dump(doc, str(path))
    loaded = weights.load(str(path), expect_profile=doc["profile"])
    assert loaded == sealed
    for a, b in zip(doc["theta"] + doc["w"], loaded["theta"] + loaded["w"]):
        assert struct.pack("<d", a) == struct.pack("<d", b)


def test_checksum_is_sha256_of_canonical_json(doc: dict[str, Any], tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    sealed = weights.dump(doc, str(path))
    body = {k: v for k, v in json.loads(path.read_text(encoding="utf-8")).items() if k != "checksum"}
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":")).encode("utf-8")
    assert sealed["checksum"] == hashlib.sha256(canonical).hexdigest()


def test_dump_is_atomic_and_leaves_no_temp_file(tmp_path: Path, doc: dict[str, Any]) -> None:
    path = tmp_path / "w.json"
    path.write_text("old", encoding="utf-8")
    weights.dump(doc, str(path))
    assert os.listdir(tmp_path) == ["w.json"]
    bad = dict(doc, theta=doc["theta"][:-1])
    with pytest.raises(WeightsError):
        weights.dump(bad, str(path))
    assert os.listdir(tmp_path) == ["w.json"]
    weights.load(str(path))  # the previous content survived the failed dump


def test_dump_accepts_tuples_and_numpy_like_scalars(tmp_path: Path) -> None:
    class FakeFloat(float):
        pass

    d = default_document("embedded")
    d["theta"] = tuple(FakeFloat(0.5) for _ in d["theta"])
    sealed = weights.dump(d, str(tmp_path / "w.json"))
    assert sealed["theta"][0] == 0.5 and type(sealed["theta"][0]) is float


def _mutations() -> dict[str, tuple[Callable[[dict[str, Any]], None], str]]:
    def drop_last(key: str) -> Callable[[dict[str, Any]], None]:
        return lambda d: d[key].pop()

    return {
        "format": (lambda d: d.update(format="other"), "format must be"),
        "version": (lambda d: d.update(version=1), "unsupported version 1"),
        "aperture": (lambda d: d["estimator"].update(aperture_rad=3.2), "estimator.aperture_rad"),
        "profile": (lambda d: d.update(profile="huge"), "unknown profile 'huge'"),
        "theta size": (drop_last("theta"), "theta has"),
        "w size": (drop_last("w"), "w has"),
        "action table": (lambda d: d["actions"]["steps_per_s"].pop(), "actions.steps_per_s must list"),
        "edges count": (lambda d: d["state_tiling"]["angle"]["inner_edges"].pop(), "state_tiling.angle.inner_edges has"),
        "speed range": (lambda d: d["actions"]["steps_per_s"][0].__setitem__(0, 1500), "outside [-1000, 1000]"),
        "missing key": (lambda d: d.pop("hyper"), "missing keys hyper"),
        "unknown key": (lambda d: d.update(extra=1), "unknown keys extra"),
        "target": (lambda d: d["hyper"].update(target="soft"), "hyper.target"),
        "use": (lambda d: d["estimator"].update(use=[0, 9]), "estimator.use = 9 outside [0, 7]"),
        "use twice": (lambda d: d["estimator"].update(use=[0, 0]), "estimator.use lists a sensor twice"),
        "calibration order": (lambda d: d["calibration"]["intensity"].reverse(), "calibration.intensity"),
        "boolean": (lambda d: d["hyper"].update(alpha=True), "hyper.alpha must be a number"),
    }


@pytest.mark.parametrize("name", sorted(_mutations()))
def test_each_malformed_document_gives_its_message(name: str, tmp_path: Path) -> None:
    mutate, message = _mutations()[name]
    d = default_document("embedded")
    mutate(d)
    path = tmp_path / "w.json"
    _write_raw(path, d)
    with pytest.raises(WeightsError) as info:
        weights.load(str(path))
    text = str(info.value)
    assert message in text and text.startswith(str(path) + ": ")
    assert "\n" not in text


def test_checksum_mismatch(tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    d = weights.dump(default_document("embedded"), str(path))
    d["theta"][3] = 1.0
    _write_raw(path, d, reseal=False)
    with pytest.raises(WeightsError, match="checksum mismatch"):
        weights.load(str(path))


@pytest.mark.parametrize("cut", [0, 1, 100, -2])
def test_truncated_or_not_json(cut: int, tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    weights.dump(default_document("embedded"), str(path))
    data = path.read_bytes()
    path.write_bytes(data[:cut] if cut else b"\x00garbage")
    with pytest.raises(WeightsError, match="not JSON or truncated|not UTF-8"):
        weights.load(str(path))


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers(literal: str, tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    weights.dump(default_document("embedded"), str(path))
    text = path.read_text(encoding="utf-8")
    start = text.index('"theta": [') + len('"theta": [')
    end = text.index(",", start)
    path.write_text(text[:start] + literal + text[end:], encoding="utf-8")
    with pytest.raises(WeightsError, match="non-finite number"):
        weights.load(str(path))


def test_non_finite_is_refused_on_dump(tmp_path: Path) -> None:
    d = default_document("embedded")
    d["w"][0] = math.nan
    with pytest.raises(WeightsError, match="non-finite"):
        weights.dump(d, str(tmp_path / "w.json"))


def test_file_too_large(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "w.json"
    weights.dump(default_document("embedded"), str(path))
    monkeypatch.setattr(weights, "MAX_FILE_BYTES", path.stat().st_size - 1)
    with pytest.raises(WeightsError, match="file too large"):
        weights.load(str(path))


def test_expect_profile_and_duplicates_and_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "w.json"
    weights.dump(default_document("embedded"), str(path))
    with pytest.raises(WeightsError, match="profile is 'embedded', expected 'full'"):
        weights.load(str(path), expect_profile="full")
    path.write_text('{"format": 1, "format": 2}', encoding="utf-8")
    with pytest.raises(WeightsError, match="duplicate key 'format'"):
        weights.load(str(path))
    with pytest.raises(WeightsError, match="cannot read"):
        weights.load(str(tmp_path / "missing.json"))


def test_action_table_matches_uniform_tile_centres() -> None:
    table = action_table(3, 0.128)
    # centres of 3 tiles over [-0.128, 0.128]: -2/3 v, 0, +2/3 v -> -666.67, 0, 666.67 steps/s
    assert table["steps_per_s"][0] == [-667, -667]
    assert table["steps_per_s"][1] == [-667, 0]
    assert table["steps_per_s"][5] == [0, 667]
    assert table["m_per_s"][8] == pytest.approx([0.128 * 2 / 3] * 2, rel=1e-15)
