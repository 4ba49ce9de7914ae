"""Property-based hostile corpus (issue 26): the readers, the config loader, the
arguments of ``infer_goal`` and the run directory, each under generated input.

The contract, for every example: a correct result or a one-line ``ValueError`` (the
``ConfigError`` of the config loader is one), never another exception, a hang or a file
of the user's touched. The default run draws :data:`FAST` examples per property (the
suite within a few seconds); the slow run (``-m slow``) draws :data:`SLOW`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from goalbayes.sim.io import MIN_SAMPLES, check_infer_arguments, load_series
from goalbayes.workflow import ConfigError, ExperimentConfig, RunDir, execute
from goalbayes.workflow.config import DemonstrationConfig, load_config

FAST = settings(
    max_examples=12,
    deadline=None,
    derandomize=True,  # the default suite draws the same examples every time
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)
SLOW = settings(FAST, max_examples=400, derandomize=False)


def _one_line(exc: BaseException) -> None:
    msg = str(exc)
    assert msg and "\n" not in msg and len(msg) < 2000, msg[:500]
    assert "Traceback" not in msg


def _both(strategy, body):
    """The property as a default test (FAST) and a slow one (SLOW)."""
    fast = FAST(given(strategy)(body))
    slow = pytest.mark.slow(SLOW(given(strategy)(body)))
    return fast, slow


# ----------------------------------------------------------------------------- readers
_CELLS = st.sampled_from(["", " ", "nan", "inf", "-1e309", "abc", "1,5", "0x10", "1e5", "٣"])


@st.composite
def csv_files(draw):
    n = draw(st.sampled_from([0, 3, MIN_SAMPLES - 1, MIN_SAMPLES, 260]))
    dt = draw(st.sampled_from([0.01, 0.02, 0.001, 1.0, 10.0]))
    jitter = draw(st.sampled_from([0.0, 0.0, 0.1, 0.3, 0.6]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    t = np.arange(n) * dt + rng.uniform(-jitter, jitter, n) * dt
    if n and draw(st.booleans()):
        t = np.delete(t, rng.integers(0, n, draw(st.integers(1, 12))))
    th = np.pi + draw(st.sampled_from([0.1, 1.5, 3.0, 200.0])) * np.sin(t)
    header = draw(
        st.sampled_from(["time,theta", "theta,time", "time,theta,theta", "t,theta", "time", ""])
    )
    lines = [header] + [f"{a!r},{b!r}" for a, b in zip(t, th, strict=True)]
    for _ in range(draw(st.integers(0, 3))):
        if len(lines) > 1:
            i = draw(st.integers(1, len(lines) - 1))
            parts = lines[i].split(",")
            parts[draw(st.integers(0, len(parts) - 1))] = draw(_CELLS)
            lines[i] = ",".join(parts)
    text = "\n".join(lines) + draw(st.sampled_from(["\n", "", "\r\n"]))
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]  # cut anywhere
    return text.encode("utf-8") if draw(st.booleans()) else draw(st.binary(max_size=300))


def _check_series(path: Path, **kwargs) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            time, theta = load_series(path, **kwargs)
    except ValueError as exc:
        _one_line(exc)
        return
    # a correct result: a uniform, finite series of the documented length
    assert time.ndim == theta.ndim == 1 and time.size == theta.size >= MIN_SAMPLES
    assert np.isfinite(time).all() and np.isfinite(theta).all()
    steps = np.diff(time)
    assert steps.min() > 0 and np.ptp(steps) <= 0.011 * np.median(steps)


def _csv_property(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "series.csv"
        path.write_bytes(data)
        _check_series(path)
        _check_series(path, segment="longest")


test_csv_reader, test_csv_reader_slow = _both(csv_files(), _csv_property)

_DTYPES = ["<f8", "<f4", "<f2", "<i8", "<c16", "|b1", "<U3", "<M8[s]"]


@st.composite
def npz_files(draw):
    n = draw(st.sampled_from([0, 5, MIN_SAMPLES, 300]))
    arrays = {}
    for name in draw(st.sampled_from([("time", "theta"), ("time",), ("theta", "time", "omega")])):
        dtype = np.dtype(draw(st.sampled_from(_DTYPES)))
        shape = draw(st.sampled_from([(n,), (2, n), (), (n + 1,)]))
        base = np.arange(int(np.prod(shape))).reshape(shape) * 0.01
        if name == "theta":
            base = np.pi + np.sin(base)
        try:
            arrays[name] = base.astype(dtype)
        except (TypeError, ValueError):
            arrays[name] = base
    return arrays, draw(st.sampled_from([None, 0, 1, 5])), draw(st.booleans())


def _npz_property(example) -> None:
    arrays, trial, compressed = example
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "series.npz"
        (np.savez_compressed if compressed else np.savez)(path, **arrays)
        _check_series(path, trial=trial)


test_npz_reader, test_npz_reader_slow = _both(npz_files(), _npz_property)


# ----------------------------------------------------------------------------- configs
_KEYS = st.sampled_from(
    [f.name for f in dataclasses.fields(DemonstrationConfig)] + ["nope", "a b", "[x]", "seed"]
)
_VALUES = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.booleans(),
    st.lists(st.integers(-5, 5), max_size=3),
)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else ("inf" if value > 0 else "-inf")
            if math.isinf(value)
            else repr(value)
        )
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml, value)) + "]"
    return str(value)


@st.composite
def config_files(draw):
    if draw(st.integers(0, 4)) == 0:
        return draw(st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)))
    items = draw(st.dictionaries(_KEYS, _VALUES, max_size=5))
    return "\n".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in items.items()).encode()


def _config_property(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "c.toml"
        path.write_bytes(data)
        try:
            cfg = load_config(DemonstrationConfig, path)
        except ConfigError as exc:
            _one_line(exc)
            return
    # a correct result: the documented ranges hold
    assert 0.0 <= cfg.theta_min < math.pi and cfg.dt > 0 and cfg.duration > cfg.transient >= 0
    assert 0 <= cfg.seed <= 2**63 - 1 and math.isfinite(cfg.dt)


test_config_loader, test_config_loader_slow = _both(config_files(), _config_property)


# ----------------------------------------------------------------------------- infer_goal
_NUMBERS = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.none(),
    st.text(max_size=5),
)
_GRIDS = st.one_of(
    st.none(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6),
    st.dictionaries(
        st.sampled_from(["G", "theta_min", "mass"]),
        st.lists(st.floats(-10, 10), min_size=0, max_size=4),
        max_size=3,
    ),
    st.text(max_size=5),
)


@st.composite
def infer_arguments(draw):
    return {
        "engine": draw(
            st.one_of(st.sampled_from(["grid", "svi", "importance"]), st.text(max_size=30))
        ),
        "grid": draw(_GRIDS),
        "num_samples": draw(_NUMBERS),
        "svi_steps": draw(_NUMBERS),
        "seed": draw(_NUMBERS),
        "table_kwargs": {"num_trials": draw(_NUMBERS)} if draw(st.booleans()) else {},
    }


@pytest.fixture(scope="module")
def demo():
    from goalbayes.sim.io import as_demonstration

    t = np.arange(600) * 0.01
    return as_demonstration(t, np.pi + 1.5 * np.sin(2 * np.pi * t / 1.8))


def _infer_property(kwargs, demo) -> None:
    try:
        check_infer_arguments(demo, **kwargs)
    except ValueError as exc:
        _one_line(exc)
        return
    # accepted: every argument is in its documented range
    assert kwargs["engine"] in ("grid", "svi", "importance")
    for k in ("num_samples", "svi_steps"):
        assert 1 <= kwargs[k] <= 10**6 and not isinstance(kwargs[k], bool)
    assert 0 <= kwargs["seed"] <= 2**63 - 1
    grid = kwargs["grid"]
    axes = grid if isinstance(grid, dict) else {"G": grid}
    for name in ("G", "theta_min"):
        if axes.get(name) is not None:
            arr = np.asarray(axes[name], dtype=float)
            assert arr.size and np.isfinite(arr).all() and 0 <= arr.min() and arr.max() < math.pi
    trials = kwargs["table_kwargs"].get("num_trials")
    assert trials is None or trials >= 2


@FAST
@given(infer_arguments())
def test_infer_arguments(demo, kwargs):
    _infer_property(kwargs, demo)


@pytest.mark.slow
@SLOW
@given(infer_arguments())
def test_infer_arguments_slow(demo, kwargs):
    _infer_property(kwargs, demo)


# ----------------------------------------------------------------------------- user files
@dataclasses.dataclass(frozen=True)
class _Toy(ExperimentConfig):
    n: int = 2


def _toy(cfg, run: RunDir):
    res = run.grid(lambda_cell, None, [(f"c{i}", i) for i in range(cfg.n)], name="g")
    run.write_text("summary_table.txt", "t\n")
    return {"total": int(sum(r["x"][0] for r in res.values()))}


def lambda_cell(shared, args):
    return {"x": [args]}


_NAMES = st.sampled_from(
    ["summary.json", "config.json", "manifest.json", "notes.txt", "cells/g/c0.npz",
     "cells/scan.tif", "summary_table.txt", ".lock", ".x.abcdefgh.goalbayes-tmp"]
)  # fmt: skip


def _files_property(example) -> None:
    names, force, fresh = example
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d) / "user"
        folder.mkdir()
        for i, name in enumerate(sorted(set(names))):
            p = folder / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(f"user file {i}".encode())
        before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                execute("toy", _toy, _Toy(), folder, force=force, fresh=fresh)
        except (ConfigError, ValueError) as exc:
            _one_line(exc)
        for p, data in before.items():
            if p.name == ".lock":
                continue
            assert p.exists() and p.read_bytes() == data, f"user file {p.name} touched"


test_users_files, test_users_files_slow = _both(
    st.tuples(st.lists(_NAMES, max_size=4), st.booleans(), st.booleans()), _files_property
)
