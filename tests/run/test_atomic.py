import json

import numpy as np
import pytest

from formation.atomic import write_json, write_npz, write_text


def test_atomic_writes_round_trip_and_leave_no_temporaries(tmp_path):
    write_text(tmp_path / "a" / "x.txt", "hello")
    write_json(tmp_path / "m.json", {"b": 1, "a": [1.5]})
    write_npz(tmp_path / "w.npz", theta=np.arange(3.0))
    assert (tmp_path / "a" / "x.txt").read_text() == "hello"
    assert json.loads((tmp_path / "m.json").read_text()) == {"a": [1.5], "b": 1}
    with np.load(tmp_path / "w.npz", allow_pickle=False) as data:
        assert data["theta"].tolist() == [0.0, 1.0, 2.0]
    assert sorted(p.name for p in tmp_path.rglob(".*")) == []


def test_failed_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "m.json"
    write_json(target, {"ok": True})
    with pytest.raises(ValueError):
        write_json(target, {"bad": float("nan")})
    assert json.loads(target.read_text()) == {"ok": True}
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]
