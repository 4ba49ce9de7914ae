"""goalbayes.sim.io: loading and validating observed angle series."""

from __future__ import annotations

import numpy as np
import pytest

from goalbayes.sim.io import MIN_SAMPLES, as_demonstration, load_series


def _series(n=600, dt=0.01):
    t = np.arange(n) * dt
    return t, np.pi + 1.5 * np.sin(2 * np.pi * t / 1.8)


def _csv(path, t, th, header="time,theta"):
    lines = [header] + [f"{a:.17g},{b:.17g}" for a, b in zip(t, th, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_csv_and_npz_round_trip(tmp_path):
    t, th = _series()
    tc, thc = load_series(_csv(tmp_path / "a.csv", t, th))
    np.savez(tmp_path / "a.npz", time=t, theta=th)
    tn, thn = load_series(tmp_path / "a.npz")
    np.testing.assert_allclose(tc, t)
    np.testing.assert_allclose(thn, th)
    np.testing.assert_allclose(thc, thn)
    demo = as_demonstration(tc, thc)
    assert demo.theta.shape == (1, len(t)) and demo.dt == pytest.approx(0.01)


def test_wrapped_angle_is_unwrapped(tmp_path):
    t = np.arange(800) * 0.01
    th = np.angle(np.exp(1j * 3.0 * t))  # rotating, wrapped to (-pi, pi]
    _, out = load_series(_csv(tmp_path / "w.csv", t, th))
    assert np.all(np.abs(np.diff(out)) < 0.1)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda p, t, th: p.write_text("time;theta\n1;2\n"), "header"),
        (lambda p, t, th: _csv(p, t, th, header="t,angle"), "header"),
        (lambda p, t, th: p.write_text("time,theta\n0.0,abc\n"), "line 2"),
        (lambda p, t, th: _csv(p, t[::-1], th), "strictly increasing"),
        (lambda p, t, th: _csv(p, t, np.where(np.arange(len(th)) == 5, np.nan, th)), "NaN"),
        (lambda p, t, th: _csv(p, t[: MIN_SAMPLES - 1], th[: MIN_SAMPLES - 1]), "too short"),
        (lambda p, t, th: p.write_bytes(b"\xff\xfe\x00garbage"), "CSV|read"),
        (lambda p, t, th: p.write_text(""), "empty"),
    ],
)
def test_bad_csv_one_line_error(tmp_path, make, match):
    t, th = _series()
    path = tmp_path / "bad.csv"
    make(path, t, th)
    with pytest.raises(ValueError, match=match) as info:
        load_series(path)
    assert "\n" not in str(info.value)


def test_bad_npz_and_paths(tmp_path):
    t, th = _series()
    np.savez(tmp_path / "m.npz", time=t)
    with pytest.raises(ValueError, match="missing"):
        load_series(tmp_path / "m.npz")
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="NPZ"):
        load_series(tmp_path / "x.npz")
    with pytest.raises(ValueError, match="no such file"):
        load_series(tmp_path / "nope.csv")
    (tmp_path / "a.json").write_text("{}")
    with pytest.raises(ValueError, match="unsupported"):
        load_series(tmp_path / "a.json")
    np.savez(tmp_path / "u.npz", time=np.cumsum(np.r_[0, np.full(599, 0.01)]) ** 1.5, theta=th)
    with pytest.raises(ValueError, match="uniformly"):
        load_series(tmp_path / "u.npz")
