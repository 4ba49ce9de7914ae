"""Hostile trajectory files: Trajectory.load on truncated, planted and inconsistent NPZ files.

Every case raises ValueError with one line naming the file and the problem (issue 15);
nothing is ever unpickled.
"""

from __future__ import annotations

import io
import json
import math
import zipfile

import numpy as np
import pytest
import torch

from goalbayes.sim import EnergyController, Pendulum, Trajectory, simulate


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A valid two-trial trajectory file and its arrays."""
    root = tmp_path_factory.mktemp("traj")
    tr = simulate(
        Pendulum(theta_min=math.pi / 8), EnergyController(0.0), duration=1.0, num_trials=2
    )
    path = tr.save(root / "good.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    return path, arrays


def _write(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def _refused(path, match):
    with pytest.raises(ValueError, match=match) as info:
        Trajectory.load(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def test_load_round_trip_still_works(saved):
    path, _ = saved
    back = Trajectory.load(path)
    assert back.theta.shape == (2, 100) and back.dt == pytest.approx(0.01)


def test_load_missing_file_and_directory(tmp_path):
    _refused(tmp_path / "nope.npz", "no such file")
    _refused(tmp_path, "is a directory")


def test_load_missing_array_is_not_a_key_error(tmp_path, saved):
    _, arrays = saved
    for key in ("header", "omega", "time"):
        kept = {k: v for k, v in arrays.items() if k != key}
        _refused(_write(tmp_path / f"no_{key}.npz", **kept), f"missing.*{key}")


def test_load_garbage_is_not_a_bad_zip_file(tmp_path):
    path = tmp_path / "garbage.npz"
    path.write_bytes(b"PK\x03\x04" + b"\x00" * 50)
    _refused(path, "NPZ")


def test_load_empty_file_is_not_an_eof_error(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    _refused(path, "NPZ")


@pytest.mark.parametrize("fraction", [0.3, 0.6, 0.9, 0.99])
def test_load_truncated_file(tmp_path, saved, fraction):
    path, _ = saved
    data = path.read_bytes()
    cut = tmp_path / f"cut{fraction}.npz"
    cut.write_bytes(data[: int(len(data) * fraction)])
    _refused(cut, "NPZ|truncated|corrupt")


def test_load_header_not_json(tmp_path, saved):
    _, arrays = saved
    bad = dict(arrays, header=np.array("{not json"))
    _refused(_write(tmp_path / "h.npz", **bad), "JSON")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"dt": -0.01}, "dt"),
        ({"dt": 0.0}, "dt"),
        ({"dt": "abc"}, "header"),
        ({"body": {"type": "Pendulum", "mass": -1.0}}, "mass"),
        ({"controller": {"type": "Rocket"}}, "controller type"),
        ({"meta": [1, 2]}, "meta"),
    ],
)
def test_load_invalid_header_values(tmp_path, saved, change, match):
    _, arrays = saved
    header = json.loads(str(arrays["header"]))
    header.update(change)
    bad = dict(arrays, header=np.array(json.dumps(header)))
    _refused(_write(tmp_path / "h.npz", **bad), match)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda a: {"omega": a["omega"][:, :-1]}, "omega has shape"),
        (lambda a: {"clamped": a["clamped"][:1]}, "clamped has shape"),
        (lambda a: {"time": a["time"][:-3]}, "theta has shape"),
        (lambda a: {"time": a["time"][None]}, "time must be 1-D"),
        (lambda a: {"theta": a["theta"][0]}, "theta has shape"),
        (lambda a: {"time": a["time"][::-1].copy()}, "strictly increasing"),
        (lambda a: {"theta": np.where(a["theta"] > 0, np.nan, a["theta"])}, "NaN"),
        (lambda a: {"clamped": a["clamped"].astype(float)}, "boolean"),
        (lambda a: {"theta": a["theta"].astype(str)}, "numeric"),
    ],
)
def test_load_inconsistent_arrays(tmp_path, saved, change, match):
    _, arrays = saved
    bad = dict(arrays, **change(arrays))
    _refused(_write(tmp_path / "s.npz", **bad), match)


def test_load_batched_header_with_unbatched_arrays(tmp_path, saved):
    _, arrays = saved
    header = json.loads(str(arrays["header"]))
    header["controller"] = {"type": "EnergyController", "goal": [0.0, 0.1], "gain": 1.0}
    bad = dict(arrays, header=np.array(json.dumps(header)))
    _refused(_write(tmp_path / "b.npz", **bad), "batched header")


def test_load_npy_and_text_named_npz(tmp_path):
    npy = tmp_path / "array.npz"
    with open(npy, "wb") as fh:
        np.save(fh, np.zeros(5))
    _refused(npy, "single .npy array")
    text = tmp_path / "text.npz"
    text.write_text("time,theta\n0,1\n")
    _refused(text, "not an NPZ archive")


def test_load_never_unpickles_a_planted_object(tmp_path, saved):
    # An object array is stored pickled inside the archive; a malicious __reduce__ would
    # run on unpickling. The load refuses it without executing anything.
    _, arrays = saved
    planted = dict(arrays, theta=np.array([{"x": 1}, {"y": 2}], dtype=object))
    path = _write(tmp_path / "planted.npz", **planted)
    _refused(path, "unreadable array|pickled")


def test_load_wrong_member_content(tmp_path, saved):
    # A zip archive whose member is not a valid .npy (a renamed zip of text files).
    _, arrays = saved
    path = tmp_path / "zipped.npz"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for k in arrays:
            zf.writestr(f"{k}.npy", b"not an array")
    path.write_bytes(buf.getvalue())
    _refused(path, "not a .npy array")


def test_save_load_of_a_loaded_file_is_identical(tmp_path, saved):
    path, _ = saved
    back = Trajectory.load(path)
    again = Trajectory.load(back.save(tmp_path / "again.npz"))
    assert torch.equal(again.theta, back.theta) and again.body == back.body


def test_save_gives_an_ordinary_file_mode(tmp_path, saved):
    # mkstemp made every trajectory file 0600, unreadable for colleagues (issue 16).
    import os

    old = os.umask(0o022)
    try:
        path = Trajectory.load(saved[0]).save(tmp_path / "shared.npz")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644


def test_save_onto_a_directory(tmp_path, saved):
    with pytest.raises(ValueError, match="is a directory"):
        Trajectory.load(saved[0]).save(tmp_path)
