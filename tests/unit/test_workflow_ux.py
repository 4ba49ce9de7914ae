"""Small things a new user meets: a short Trajectory repr, a quick command line."""

from __future__ import annotations

import json
import subprocess
import sys

import torch

from goalbayes.sim import EnergyController, Pendulum, simulate


def test_trajectory_repr_is_one_short_line():
    traj = simulate(
        Pendulum(theta_min=0.39), EnergyController(torch.linspace(0.0, 0.9, 19)),
        duration=2.0, num_trials=2, seed=0,
    )  # fmt: skip
    text = repr(traj)
    assert "\n" not in text and len(text) < 300, text
    assert "batch=(19, 2)" in text and "steps=200" in text and "dt=0.01" in text
    assert "goal=<19 values 0..0.9>" in text and "theta_min=0.39" in text
    assert "tensor(" not in text


def _modules_after(argv: list[str]) -> dict:
    """Run the CLI's main in a fresh interpreter; the set of heavy modules it imported."""
    code = (
        "import json, sys, contextlib, io\n"
        "from goalbayes.cli import main\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()) as e:\n"
        f"    rc = main({argv!r})\n"
        "heavy = sorted(m for m in ('torch', 'pyro', 'arviz', 'numba', 'matplotlib', 'scipy',"
        " 'sklearn', 'pandas') if m in sys.modules)\n"
        "print(json.dumps({'rc': rc, 'heavy': heavy, 'err': e.getvalue()}))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_config_command_imports_no_torch():
    # `goalbayes config NAME` reads a Config class: the numerical stack stays unloaded
    # (import set, not time: the machine's load decides the time)
    done = _modules_after(["config", "fig10_completion"])
    assert done["rc"] == 0, done["err"]
    assert not {"torch", "pyro", "arviz", "numba", "matplotlib"} & set(done["heavy"]), done


def test_lazy_packages_export_every_name_and_the_criteria_agree():
    import goalbayes.studies.completion as completion
    import goalbayes.symbols as symbols
    from goalbayes.dimension import selection
    from goalbayes.symbols import method

    for package in (symbols, completion):
        for name in package.__all__:
            assert getattr(package, name) is not None, name
        assert set(package.__all__) <= set(dir(package))
    assert method.CRITERIA == selection.CRITERIA


def test_report_explains_the_t_test_rows(tmp_path):
    import goalbayes.experiments.fig10_completion as fig10
    from goalbayes.workflow.report import build_report

    (tmp_path / "fig10_completion").mkdir()
    rec = {"t": 10.21, "df": 12, "best_goal": 0.15}
    summary = {"conditions": {"same": rec}}
    (tmp_path / "fig10_completion" / "summary.json").write_text(json.dumps(summary))
    text = build_report(tmp_path, [fig10])
    assert "| same: mimic t-test, log-lik of G < theta_min vs G >= theta_min |" in text
    assert "t(12) = 10.21; best G = 0.15 rad" in text
    assert fig10.REPORT_NOTE in text and "df = number of candidate values - 2" in text


def test_progress_bars_on_request_and_off_by_flag(capsys):
    from goalbayes.models.goal_table import _stage_bar

    for enabled in (True, False):
        bar = _stage_bar(enabled, 40)
        for stage in ("simulating candidates", "symbolising candidates", "likelihood", None):
            bar.stage(stage)
        err = capsys.readouterr().err
        assert ("likelihood table" in err and "4/4" in err) is enabled, err
