"""Hostile user files for ``goalbayes infer``: encodings, units, sizes, truncation, planted files.

Every case raises ValueError with one line naming the file and the problem (issue 15, 16),
or, for the files the project writes itself, is read.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import torch

from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.sim.io import as_demonstration, load_series


def _swing(n=600, dt=0.01, amplitude=1.5):
    """A radian series (0 = top) swinging about the bottom with a 1.8-s period."""
    t = np.arange(n) * dt
    return t, np.pi + amplitude * np.sin(2 * np.pi * t / 1.8)


def _csv(path, t, th, header="time,theta", encoding="utf-8"):
    lines = [header] + [f"{a:.17g},{b:.17g}" for a, b in zip(t, th, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding=encoding)
    return path


def _refused(path, match, **kwargs):
    with pytest.raises(ValueError, match=match) as info:
        load_series(path, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


@pytest.fixture(scope="module")
def trajectories(tmp_path_factory):
    """Trajectory.save files: one trial, three trials, a batched 2 x 2 run."""
    root = tmp_path_factory.mktemp("own")
    body = Pendulum(theta_min=math.pi / 8)
    one = simulate(body, EnergyController(0.0), duration=6.0, seed=1)
    three = simulate(body, EnergyController(0.0), duration=6.0, num_trials=3, seed=2)
    grid = simulate(body, EnergyController(torch.tensor([0.0, 0.3])), duration=6.0, num_trials=2)
    return {
        "one": (one.save(root / "one.npz"), one),
        "three": (three.save(root / "three.npz"), three),
        "grid": (grid.save(root / "grid.npz"), grid),
    }


# ----------------------------------------------------------------------------- encodings
def test_utf8_bom_csv_is_accepted(tmp_path):
    # Excel's "CSV UTF-8" starts with a byte-order mark; it used to hide the time column.
    t, th = _swing()
    time, theta = load_series(_csv(tmp_path / "bom.csv", t, th, encoding="utf-8-sig"))
    np.testing.assert_allclose(theta, th)


def test_utf16_csv_is_a_clear_error(tmp_path):
    t, th = _swing()
    _refused(_csv(tmp_path / "u16.csv", t, th, encoding="utf-16"), "UTF-8")


def test_csv_field_beyond_the_csv_module_limit(tmp_path):
    # A field longer than csv.field_size_limit() raised a bare _csv.Error traceback.
    path = tmp_path / "long.csv"
    path.write_text("time,theta\n0," + "1" * (csv.field_size_limit() + 10) + "\n")
    _refused(path, "longer than")


def test_csv_with_a_huge_header_field(tmp_path):
    path = tmp_path / "head.csv"
    path.write_text("x" * 5000 + ",y\n0,1\n")
    msg = _refused(path, "header must name")
    assert len(msg) < 300


def test_binary_garbage_named_csv(tmp_path):
    path = tmp_path / "bin.csv"
    path.write_bytes(bytes(range(256)) * 10)
    _refused(path, "UTF-8|header|CSV")


# ----------------------------------------------------------------------------- paths, formats
def test_directory_is_reported_as_a_directory(tmp_path):
    (tmp_path / "data.csv").mkdir()
    _refused(tmp_path / "data.csv", "is a directory")


def test_npy_named_npz(tmp_path):
    path = tmp_path / "series.npz"
    with open(path, "wb") as fh:
        np.save(fh, np.stack(_swing()))
    _refused(path, "single .npy array")


def test_text_named_npz(tmp_path):
    t, th = _swing()
    _refused(_csv(tmp_path / "series.npz", t, th), "not an NPZ archive")


def test_truncated_npz(tmp_path):
    t, th = _swing()
    path = tmp_path / "cut.npz"
    np.savez_compressed(path, time=t, theta=th)
    path.write_bytes(path.read_bytes()[:-40])
    _refused(path, "NPZ|truncated|corrupt")


def test_planted_pickle_in_npz_is_never_loaded(tmp_path):
    t, _ = _swing()
    path = tmp_path / "planted.npz"
    np.savez(path, time=t, theta=np.array([object()] * t.size, dtype=object))
    _refused(path, "unreadable|pickled")


# ----------------------------------------------------------------------------- own files
def test_reads_a_trajectory_save_file(trajectories):
    # Failed with "time and theta must be 1-D" (issue 16).
    path, traj = trajectories["one"]
    time, theta = load_series(path)
    assert time.shape == (traj.num_steps,)
    np.testing.assert_array_equal(theta, np.unwrap(traj.theta[0].numpy()))


def test_multi_trial_trajectory_file_needs_a_trial(trajectories):
    path, traj = trajectories["three"]
    _refused(path, "3 trials.*trial=N")
    _, theta = load_series(path, trial=2)
    np.testing.assert_array_equal(theta, np.unwrap(traj.theta[2].numpy()))
    _refused(path, "trial must be in", trial=3)


def test_batched_trajectory_file_takes_a_flat_trial_index(trajectories):
    path, traj = trajectories["grid"]
    _refused(path, "4 trials")
    _, theta = load_series(path, trial=3)
    np.testing.assert_array_equal(theta, np.unwrap(traj.theta[1, 1].numpy()))


def test_two_dimensional_theta_npz(tmp_path):
    t, th = _swing()
    path = tmp_path / "rows.npz"
    np.savez(path, time=t, theta=np.stack([th, th + 0.1]))
    _refused(path, "2 series.*trial=N")
    _, out = load_series(path, trial=1)
    np.testing.assert_allclose(out, th + 0.1)


def test_trial_on_a_single_series_is_refused(tmp_path):
    t, th = _swing()
    _refused(_csv(tmp_path / "a.csv", t, th), "trial", trial=1)


# ----------------------------------------------------------------------------- units
def test_times_in_milliseconds(tmp_path):
    # Used to fail later with "movement 0 has 2 samples".
    t, th = _swing()
    _refused(_csv(tmp_path / "ms.csv", t * 1000.0, th), "milliseconds")


def test_ten_hertz_series_is_too_coarse_for_the_simulator(tmp_path):
    # Data at 10 Hz made the candidate simulation return NaN ("contains NaN or inf").
    t, th = _swing(n=400, dt=0.1)
    _refused(_csv(tmp_path / "10hz.csv", t, th), "too coarse")


def test_nanosecond_sampling_refused_with_what_would_fit(tmp_path):
    # dt = 1e-8 s: the candidates would have asked for about 48 GB.
    t, th = _swing(n=400, dt=1e-8)
    msg = _refused(_csv(tmp_path / "fine.csv", t, th), "implausibly fine")
    assert "GiB" in msg and "dt >=" in msg


@pytest.mark.parametrize(
    "angles",
    [
        lambda th: np.degrees(th),  # a swing in degrees, 0..360
        lambda th: np.degrees(np.angle(np.exp(1j * th))),  # wrapped degrees, -180..180
        lambda th: 180.0 + 0.01 * np.sin(np.arange(th.size)),  # at rest at the bottom
    ],
)
def test_angles_in_degrees(tmp_path, angles):
    # Degrees gave the prior back as the posterior with exit 0.
    t, th = _swing()
    _refused(_csv(tmp_path / "deg.csv", t, angles(th)), "degrees")


def test_absurd_angles(tmp_path):
    t, th = _swing()
    _refused(_csv(tmp_path / "huge.csv", t, th * 1e300), "not physical")


def test_absurd_times(tmp_path):
    t, th = _swing()
    _refused(_csv(tmp_path / "huge_t.csv", t * 1e300, th), "time|coarse")


def test_angular_speed_the_body_cannot_reach(tmp_path):
    # 20 rad amplitude at 5 Hz: |omega| up to 630 rad/s.
    t = np.arange(600) * 0.01
    _refused(_csv(tmp_path / "fast.csv", t, np.pi + 3.0 * np.sin(2 * np.pi * 5.0 * t)), "speeds")


def test_angular_acceleration_the_body_cannot_produce(tmp_path):
    # Sample-to-sample jitter of 0.03 rad: speeds stay plausible, accelerations reach
    # about 2000 rad/s^2.
    t, th = _swing()
    jitter = 0.03 * np.random.default_rng(0).standard_normal(t.size)
    _refused(_csv(tmp_path / "jitter.csv", t, th + jitter), "accelerations")


def test_checks_use_the_given_body(tmp_path):
    # dt = 0.05 s is too coarse for a 10-cm pendulum but fine for the default 1-m one.
    t, th = _swing(n=400, dt=0.05, amplitude=0.5)
    path = _csv(tmp_path / "a.csv", t, th)
    load_series(path)
    _refused(path, "too coarse", body=Pendulum(length=0.1))


def test_as_demonstration_refuses_degrees():
    t, th = _swing()
    with pytest.raises(ValueError, match="degrees"):
        as_demonstration(t, np.degrees(th))


def test_a_plausible_noisy_measurement_is_accepted(tmp_path):
    # 0.005 rad measurement noise on a simulated goal-failed demonstration is fine.
    tr = simulate(Pendulum(theta_min=math.pi / 8), EnergyController(0.0), duration=20.0)
    th = tr.theta[0].numpy() + 0.005 * np.random.default_rng(1).standard_normal(tr.num_steps)
    time, theta = load_series(_csv(tmp_path / "noisy.csv", tr.time.numpy(), th))
    assert theta.shape == th.shape
