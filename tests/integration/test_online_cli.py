"""``goalbayes infer --online``: one line per swing, from a file or standard input (issue 25)."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from goalbayes.cli import main
from goalbayes.sim import EnergyController, Pendulum, simulate


@pytest.fixture(scope="module")
def series_csv(tmp_path_factory):
    """A 12-s goal-failed series (development seed 5) as ``time,theta`` CSV text."""
    demo = simulate(Pendulum(), EnergyController(0.0), duration=16.0, seed=5).drop(4.0)
    t = demo.time.numpy() - float(demo.time[0])
    theta = demo.theta.reshape(-1).tolist()
    rows = "\n".join(f"{a:.2f},{b!r}" for a, b in zip(t, theta, strict=True))
    return "time,theta\n" + rows + "\n"


def test_file_and_stdin_give_the_same_lines(tmp_path, series_csv, capsys, monkeypatch):
    """A file and the same rows on standard input print the same swing lines and write
    the sequence, its JSON and the plot into the run folder."""
    path = tmp_path / "demo.csv"
    path.write_text(series_csv)
    base = ["infer", "--online", "--smoke", "--no-cache", "--quiet"]
    assert main([*base[:1], str(path), *base[1:], "--out", str(tmp_path / "a")]) == 0
    out_file = capsys.readouterr().out
    monkeypatch.setattr("sys.stdin", io.StringIO(series_csv))
    assert main([*base[:1], "-", *base[1:], "--out", str(tmp_path / "b")]) == 0
    out_stdin = capsys.readouterr().out
    swings = [line for line in out_file.splitlines() if line.startswith("swing")]
    assert len(swings) >= 3 and "P(G < 0.393)" in swings[0] and "90 %" in swings[0]
    assert swings == [line for line in out_stdin.splitlines() if line.startswith("swing")]
    for run in ("a", "b"):
        folder = tmp_path / run
        assert {"online.csv", "online.json", "online_infeasible.png"} <= {
            p.name for p in folder.iterdir()
        }
        data = json.loads((folder / "online.json").read_text())
        assert len(data["swings"]) == len(swings)
        assert np.all(np.diff([s["time"] for s in data["swings"]]) > 0)


def test_online_refuses_offline_options_and_stdin_needs_online(tmp_path, capsys):
    assert main(["infer", "--online", "-", "--engine", "svi"]) == 2
    assert "--online takes no --engine" in capsys.readouterr().err
    assert main(["infer", "-"]) == 2
    assert "needs --online" in capsys.readouterr().err


def test_a_stream_that_is_not_uniform_is_refused_at_its_sample():
    """Standard input cannot be resampled as it arrives: a jittered step (2 ms at 50 Hz)
    or a dropped sample is refused with the sample's number and time; a uniform step, in
    the float sums of CSV times, passes."""
    from goalbayes.experiments import load
    from goalbayes.workflow import ConfigError

    check_step = load("online_posterior").check_step
    check_step(3, 0.03, 0.02, 0.01)  # 0.03 - 0.02 is 0.00999... in binary
    with pytest.raises(ConfigError, match=r"sample 7 \(time 0\.142\)"):
        check_step(7, 0.142, 0.12, 0.02)
    with pytest.raises(ConfigError, match="0.04 s after the one before"):
        check_step(9, 0.2, 0.16, 0.02)
