"""Lab files (issue 23) and the readers' second hostile corpus (issue 26): jitter, gaps,
another interval, rows that cannot be used, cut files, repeated columns, complex values,
files that are not regular files, compression bombs.

Each case is either read correctly or refused with one line naming the file (and the row).
"""

from __future__ import annotations

import os
import warnings
import zipfile

import numpy as np
import pytest

from goalbayes.sim.io import JITTER_TOLERANCE, MAX_GAP_SAMPLES, load_series


def _swing(n=600, dt=0.01, amplitude=1.5, t=None):
    """A radian series (0 = top) swinging about the bottom with a 1.8-s period."""
    t = np.arange(n) * dt if t is None else t
    return t, np.pi + amplitude * np.sin(2 * np.pi * t / 1.8)


def _csv(path, t, th, header="time,theta", end="\n"):
    lines = [header] + [f"{a:.17g},{b:.17g}" for a, b in zip(t, th, strict=True)]
    path.write_text("\n".join(lines) + end, encoding="utf-8")
    return path


def _refused(path, match, **kwargs):
    with pytest.raises(ValueError, match=match) as info:
        load_series(path, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg, msg
    return msg


# ----------------------------------------------------------------------------- jitter
def test_jitter_within_tolerance_is_resampled_by_a_cubic_spline(tmp_path):
    """+-1 ms jitter on a 10-ms series was refused ("not uniformly sampled")."""
    rng = np.random.default_rng(0)
    t_true = np.arange(600) * 0.01
    t = t_true + rng.uniform(-0.001, 0.001, t_true.size)
    t, th = _swing(t=t)
    time, theta = load_series(_csv(tmp_path / "j.csv", t, th))
    np.testing.assert_allclose(np.diff(time), 0.01, rtol=0.02)
    # the spline through the jittered samples recovers the smooth angle to ~1e-6 rad
    _, truth = _swing(t=time)
    assert np.max(np.abs(theta - truth)) < 1e-4


def test_jitter_beyond_tolerance_is_refused_naming_the_sample(tmp_path):
    t = np.arange(600) * 0.01
    t[300] = t[299] + 0.01 * (1 - JITTER_TOLERANCE) * 0.5  # a step of 3.75 ms
    t, th = _swing(t=t)
    msg = _refused(_csv(tmp_path / "j.csv", t, th), "jitter")
    assert "sample 300" in msg


def test_uniform_series_is_used_unchanged(tmp_path):
    """The clean-data path: no resampling, the numbers as written."""
    t, th = _swing()
    _, theta = load_series(_csv(tmp_path / "u.csv", t, th))
    np.testing.assert_array_equal(theta, th)


# ----------------------------------------------------------------------------- gaps
def test_short_gaps_are_interpolated_and_reported(tmp_path):
    """One dropped sample was refused; now filled, with a warning naming count and place."""
    t, th = _swing()
    keep = np.ones(t.size, bool)
    keep[[100, 400, 401]] = False
    with pytest.warns(UserWarning, match=r"3 dropped sample\(s\) in 2 gap\(s\).*after sample 99"):
        time, theta = load_series(_csv(tmp_path / "g.csv", t[keep], th[keep]))
    assert time.size == t.size
    np.testing.assert_allclose(theta, th, atol=1e-4)


def test_long_gap_is_refused_unless_the_longest_segment_is_asked_for(tmp_path):
    t, th = _swing(n=900)
    keep = np.ones(t.size, bool)
    keep[200 : 200 + MAX_GAP_SAMPLES + 5] = False
    path = _csv(tmp_path / "g.csv", t[keep], th[keep])
    msg = _refused(path, "samples missing after sample 199")
    assert "--segment longest" in msg
    with pytest.warns(UserWarning, match="longest part"):
        time, theta = load_series(path, segment="longest")
    assert time.size == 900 - 210 and time[0] == pytest.approx(2.1)
    np.testing.assert_allclose(theta, th[210:], atol=1e-12)
    _refused(path, "segment must be", segment="shortest")


# ----------------------------------------------------------------------------- --dt
def test_dt_resamples_or_is_refused(tmp_path):
    """`--dt 0.02` on a 0.01-s series changed nothing."""
    t, th = _swing(n=1200)
    path = _csv(tmp_path / "s.csv", t, th)
    time, theta = load_series(path, dt=0.02)
    np.testing.assert_allclose(np.diff(time), 0.02)
    assert time.size == 600
    np.testing.assert_allclose(theta, th[::2], atol=1e-6)
    _refused(path, "finer than the series", dt=0.005)
    _refused(path, "positive number", dt=-1.0)
    _refused(path, "need >= 200", dt=0.1)


# ----------------------------------------------------------------------------- rows
def test_empty_cell_names_row_and_reason(tmp_path):
    t, th = _swing()
    path = _csv(tmp_path / "e.csv", t, th)
    lines = path.read_text().splitlines()
    lines[10] = f"{t[9]:.17g},"
    path.write_text("\n".join(lines) + "\n")
    _refused(path, "line 11: empty cell in column theta")
    lines[10] = f"{t[9]:.17g},abc"
    path.write_text("\n".join(lines) + "\n")
    _refused(path, "line 11: theta value 'abc' is not a number")
    lines[10] = f"{t[9]:.17g}"
    path.write_text("\n".join(lines) + "\n")
    _refused(path, "line 11: no theta value")


def test_csv_cut_in_the_middle_of_a_number_drops_that_row(tmp_path):
    """The cut last value was read as if whole."""
    t, th = _swing()
    path = _csv(tmp_path / "c.csv", t, th)
    text = path.read_text().rstrip("\n")
    path.write_text(text[:-9])  # the last theta loses 9 of its 17 digits
    with pytest.warns(UserWarning, match="line 601, the last, was not used"):
        time, theta = load_series(path)
    assert time.size == t.size - 1
    np.testing.assert_array_equal(theta, th[:-1])


def test_final_row_without_newline_is_kept_when_whole(tmp_path):
    t, th = _swing()
    path = _csv(tmp_path / "n.csv", t, th, end="")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        time, _ = load_series(path)
    assert time.size == t.size


def test_repeated_columns_are_refused(tmp_path):
    """`time,theta,theta` used the first column silently."""
    t, th = _swing()
    lines = ["time,theta,theta"] + [f"{a!r},{b!r},{b + 1!r}" for a, b in zip(t, th, strict=True)]
    path = tmp_path / "d.csv"
    path.write_text("\n".join(lines) + "\n")
    _refused(path, "column theta appears 2 times")


# ----------------------------------------------------------------------------- values
def test_complex_npz_is_refused(tmp_path):
    """A complex NPZ dropped the imaginary part with only a warning."""
    t, th = _swing()
    np.savez(tmp_path / "c.npz", time=t, theta=th + 1e-3j)
    _refused(tmp_path / "c.npz", "complex")


def test_float16_times_say_float16(tmp_path):
    """float16 times said "not strictly increasing"."""
    t, th = _swing()
    np.savez(tmp_path / "h.npz", time=t.astype(np.float16), theta=th)
    _refused(tmp_path / "h.npz", "stored as float16")


def test_huge_times_are_not_called_nan(tmp_path):
    t, th = _swing()
    np.savez(tmp_path / "b.npz", time=t * 1e300 - 1e300, theta=th)
    msg = _refused(tmp_path / "b.npz", "too coarse|too large")
    assert "NaN" not in msg


# ----------------------------------------------------------------------------- not files
def test_fifo_device_and_symlink_loop_say_what_they_are(tmp_path):
    """All three said "does not exist" (and a FIFO blocked)."""
    fifo = tmp_path / "p.csv"
    os.mkfifo(fifo)
    _refused(fifo, "named pipe")
    loop = tmp_path / "loop.csv"
    loop.symlink_to(loop)
    _refused(loop, "symbolic link loop")
    broken = tmp_path / "broken.csv"
    broken.symlink_to(tmp_path / "gone.csv")
    _refused(broken, "broken symbolic link")
    with pytest.raises(ValueError, match="device"):
        load_series("/dev/zero.csv" if os.path.exists("/dev/zero.csv") else _devzero(tmp_path))


def _devzero(tmp_path):
    link = tmp_path / "zero.csv"
    link.symlink_to("/dev/zero")
    return link


def test_deflate_bomb_is_refused_before_inflating(tmp_path):
    """A 14-MB bomb allocated 3 GiB before it was refused; here 64 MiB of zeros."""
    path = tmp_path / "bomb.npz"
    t, _ = _swing()
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("time.npy", "w") as fh:
            np.lib.format.write_array(fh, t)
        with zf.open("theta.npy", "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (8 * 2**20,)}
            )
            chunk = bytes(2**20)
            for _ in range(64):
                fh.write(chunk)
    _refused(path, "compression bomb")


def test_forged_npy_header_is_refused(tmp_path):
    """A member declaring a huge array it does not hold."""
    path = tmp_path / "forged.npz"
    t, _ = _swing()
    with zipfile.ZipFile(path, "w") as zf:
        with zf.open("time.npy", "w") as fh:
            np.lib.format.write_array(fh, t)
        with zf.open("theta.npy", "w") as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
            )
            fh.write(bytes(800))
    _refused(path, "declares an array")


# ------------------------------------------------- the corpus's lab files (issue 23)
@pytest.fixture(scope="module")
def pendulum_movement():
    """60 s of the default body (G = 0, theta_min pi/8) at its 0.01-s step (tuning seed 4002)."""
    from benchmarks.recordings_corpus import movement

    return movement(4002, np.pi / 8, 0.0, 60.0)


def _lab_file(tmp_path, movement, kind):
    """A 50-Hz, 2-mrad, 12-bit recording written as the corpus writes a lab's export."""
    from benchmarks.recordings_corpus import lab_samples, write_lab_csv
    from goalbayes.sim.sensor import Sensor, bits_to_step

    sensor = Sensor(0.02, 2e-3, bits_to_step(12))
    t, th = lab_samples(movement, sensor, kind, seed=4002)
    path = tmp_path / f"{kind}.csv"
    write_lab_csv(path, t, th)
    return path, t, th, sensor


def test_a_jittered_lab_file_is_resampled_at_its_own_interval_and_reported(
    tmp_path, pendulum_movement
):
    """+-1 ms jitter at 50 Hz: read, resampled onto a 0.02-s grid (the fitted interval, not
    the median step, which was 0.1 % off and made the grid drift a whole interval against
    the samples), the jitter named; the noise estimate sees the sensor's noise and
    rounding (the resampled values lie on no grid), within the issue's 20 %."""
    from goalbayes.sim.io import as_demonstration
    from goalbayes.sim.sensor import estimate_sensor

    path, t, th, sensor = _lab_file(tmp_path, pendulum_movement, "jitter")
    assert np.ptp(np.diff(t)) > 0.003  # the file's steps do vary by +-2 ms
    with pytest.warns(UserWarning, match=r"timestamp jitter\); resampled onto a uniform 0\.02-s"):
        time, theta = load_series(path)
    np.testing.assert_allclose(np.diff(time), 0.02, rtol=1e-5)
    assert abs(time.size - t.size) <= 1
    est = estimate_sensor(as_demonstration(time, theta, theta_min=np.pi / 8))
    seen = np.hypot(sensor.noise_sd, sensor.quantisation / np.sqrt(12))
    assert est.sensor.quantisation == 0.0
    assert est.sensor.noise_sd == pytest.approx(seen, rel=0.2)


def test_a_lab_file_with_1_percent_dropped_samples_is_filled_and_reported(
    tmp_path, pendulum_movement
):
    """1 % of the samples dropped: every gap filled by the spline and counted in the
    warning; the kept samples are the file's values, still on the 12-bit grid, which the
    estimate reads; the noise estimate within the issue's 20 %."""
    from goalbayes.sim.io import as_demonstration
    from goalbayes.sim.sensor import estimate_sensor

    path, t, th, sensor = _lab_file(tmp_path, pendulum_movement, "gaps")
    full = round((t[-1] - t[0]) / 0.02) + 1
    dropped = full - t.size
    assert 0.005 * full < dropped < 0.02 * full
    with pytest.warns(UserWarning, match=rf"{dropped} dropped sample\(s\) in \d+ gap\(s\)"):
        time, theta = load_series(path)
    assert time.size == full
    np.testing.assert_allclose(np.diff(time), 0.02, rtol=1e-9)
    kept = np.isin(np.rint(time / 0.02), np.rint(t / 0.02))
    np.testing.assert_allclose(theta[kept], np.unwrap(th), atol=1e-8)
    est = estimate_sensor(as_demonstration(time, theta, theta_min=np.pi / 8))
    assert est.sensor.quantisation == pytest.approx(sensor.quantisation, rel=1e-6)
    assert est.sensor.noise_sd == pytest.approx(sensor.noise_sd, rel=0.2)
