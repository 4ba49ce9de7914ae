"""The second hostile corpus of issue 26, run as a user would: each case a fresh process
(the command line, or a few lines of Python), timed, its exit code, stderr and the user's
files checked. Prints one row per case and the totals the issue's targets count.

    python benchmarks/hostile_corpus.py [OUT.json]

Counted per case: a crash (killed by a signal), a hang (over 30 s, or the 120-s timeout),
a traceback or ``unexpected`` error, a user file changed or lost, and "silent garbage" (the
case's own check that the answer or refusal is the right one failed).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

PY = sys.executable
ROOT = Path(__file__).resolve().parents[1]


def swing_csv(path: Path, n: int = 800, dt: float = 0.01) -> Path:
    t = np.arange(n) * dt
    th = np.pi + 1.5 * np.sin(2 * np.pi * t / 1.8)
    rows = "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, th, strict=True))
    path.write_text("time,theta\n" + rows)
    return path


def bomb(path: Path) -> None:
    """An NPZ whose theta member is 3 GiB of zeros deflated to a few MB (the issue's 14 MB)."""
    import zipfile

    t = np.arange(800) * 0.01
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("time.npy", "w") as fh:
            np.lib.format.write_array(fh, t)
        with zf.open("theta.npy", "w", force_zip64=True) as fh:
            header = {"descr": "<f8", "fortran_order": False, "shape": (384 * 2**20,)}
            np.lib.format.write_array_header_1_0(fh, header)
            zeros = bytes(2**24)
            for _ in range(192):
                fh.write(zeros)


def tree_digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


def cases(tmp: Path) -> list[dict]:
    """(name, argv or python code, user folder to watch, expected exit, needle)."""
    data = swing_csv(tmp / "demo.csv")
    user = tmp / "user"
    user.mkdir()
    (user / "summary.json").write_text('{"mine": 1}')
    (user / "posterior.nc").write_text("my posterior")
    cellsuser = tmp / "cellsuser"
    (cellsuser / "cells").mkdir(parents=True)
    (cellsuser / "cells" / "scan.tif").write_text("years")
    fake = tmp / "fake"
    fake.mkdir()
    (fake / "manifest.json").write_text('{"experiment": "x"}')
    fifo = tmp / "pipe.toml"
    os.mkfifo(fifo)
    fifo_csv = tmp / "pipe.csv"
    os.mkfifo(fifo_csv)
    loop = tmp / "loop.csv"
    loop.symlink_to(loop)
    (tmp / "deep.toml").write_text("a = " + "[" * 100_000 + "1" + "]" * 100_000 + "\n")
    (tmp / "seed.toml").write_text("seed = 99999999999999999999\n")
    (tmp / "engine.toml").write_text('engine = "' + "x" * 2**20 + '"\n')
    (tmp / "dt.toml").write_text("dt = 0.3\n")
    (tmp / "trials.toml").write_text("num_trials = 1\n")
    (tmp / "smoke.toml").write_text("duration = 45.0\n")
    bomb(tmp / "bomb.npz")
    home = tmp / "home"
    home.mkdir()
    (home / "notes.txt").write_text("mine")
    infer = [PY, "-m", "goalbayes.cli", "infer", str(data), "--smoke", "--no-cache"]
    run04 = [PY, "-m", "goalbayes.cli", "run", "fig04_demonstrations", "--smoke", "--no-cache"]
    cfg = [PY, "-m", "goalbayes.cli", "config", "goal_posterior", "--config"]

    def py(*parts: str) -> list[str]:
        return [PY, "-c", "\n".join(textwrap.dedent(p) for p in parts)]

    series = """
        import numpy as np, warnings
        from goalbayes.sim.io import load_series
        t = np.arange(800) * 0.01
        th = np.pi + 1.5 * np.sin(2 * np.pi * t / 1.8)
        """
    return [
        dict(name="infer --out a user's folder", argv=infer + ["--out", str(user)], watch=user,
             code=2, needle="not a run directory"),
        dict(name="infer --out /", argv=infer + ["--out", "/", "--force"], code=2,
             needle="file-system root"),
        dict(name="infer --out ~", argv=infer + ["--out", str(home), "--force"], watch=home,
             env={"HOME": str(home)}, code=2, needle="home folder"),
        dict(name="run --out a user's folder", argv=run04 + ["--out", str(user)], watch=user,
             code=2, needle="not a run directory"),
        dict(name="run --fresh into cells/ of a user", argv=run04 + ["--out", str(cellsuser),
             "--fresh"], watch=cellsuser, code=2, needle="not a run directory"),
        dict(name="fake manifest", argv=run04 + ["--out", str(fake)], watch=fake, code=2,
             needle="not a run directory"),
        dict(name="--config /dev/zero", argv=cfg + ["/dev/zero"], code=2, needle="is a device"),
        dict(name="--config FIFO", argv=cfg + [str(fifo)], code=2, needle="named pipe"),
        dict(name="data file FIFO", argv=infer[:4] + [str(fifo_csv)], code=2, needle="named pipe"),
        dict(name="data file symlink loop", argv=infer[:4] + [str(loop)], code=2,
             needle="symbolic link loop"),
        dict(name="100 000-deep TOML", argv=cfg + [str(tmp / "deep.toml")], code=2,
             needle="too deeply"),
        dict(name="seed 99999999999999999999 (flag)", argv=[PY, "-m", "goalbayes.cli", "config",
             "goal_posterior", "--seed", "99999999999999999999"], code=2, needle="--seed"),
        dict(name="seed 99999999999999999999 (config)", argv=cfg + [str(tmp / "seed.toml")],
             code=2, needle="9223372036854775807"),
        dict(name="1-MB engine string", argv=cfg + [str(tmp / "engine.toml")], code=2,
             needle="characters", max_err=400),
        dict(name="dt = 0.3", argv=[PY, "-m", "goalbayes.cli", "run", "goal_posterior", "--smoke",
             "--config", str(tmp / "dt.toml"), "--out", str(tmp / "dtrun")], code=2,
             needle="finer dt"),
        dict(name="num_trials = 1", argv=cfg + [str(tmp / "trials.toml")], code=2,
             needle="num_trials"),
        dict(name="--smoke over --config", argv=cfg + [str(tmp / "smoke.toml"), "--smoke"],
             code=0, needle="--smoke replaced values"),
        dict(name="infer --dt finer than the series", argv=infer[:5] + ["--dt", "0.001",
             "--out", str(tmp / "dtfine")], code=2, needle="finer than the series"),
        dict(name="deflate bomb NPZ (14 MB -> 3 GiB)", argv=py(series, f"""
            load_series({str(tmp / 'bomb.npz')!r})
            """), code=1, needle="MiB"),
        dict(name="CSV cut mid-number", argv=py(series, f"""
            p = {str(tmp / 'cut.csv')!r}
            rows = [f"{{float(a)!r}},{{float(b)!r}}" for a, b in zip(t, th)]
            text = "time,theta\\n" + "\\n".join(rows) + "\\n"
            open(p, "w").write(text.rstrip()[:-9])
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                tt, yy = load_series(p)
            assert len(tt) == 799 and "looks cut" in str(w[-1].message)
            print("ok")
            """), code=0, needle=""),
        dict(name="time,theta,theta", argv=py(series, f"""
            p = {str(tmp / 'dup.csv')!r}
            rows = "".join(f"{{a}},{{b}},{{b}}\\n" for a, b in zip(t, th))
            open(p, "w").write("time,theta,theta\\n" + rows)
            load_series(p)
            """), code=1, needle="appears 2 times"),
        dict(name="complex NPZ", argv=py(series, f"""
            p = {str(tmp / 'c.npz')!r}; np.savez(p, time=t, theta=th + 1j); load_series(p)
            """), code=1, needle="complex"),
        dict(name="float16 times", argv=py(series, f"""
            p = {str(tmp / 'h.npz')!r}; np.savez(p, time=t.astype(np.float16), theta=th)
            load_series(p)
            """), code=1, needle="float16"),
        dict(name="jitter +-1 ms accepted", argv=py(series, f"""
            p = {str(tmp / 'j.npz')!r}
            tj = t + np.random.default_rng(0).uniform(-1e-3, 1e-3, t.size)
            np.savez(p, time=tj, theta=np.pi + 1.5 * np.sin(2 * np.pi * tj / 1.8))
            tt, yy = load_series(p)
            assert np.allclose(np.diff(tt), 0.01, rtol=0.02)
            assert np.max(np.abs(yy - (np.pi + 1.5 * np.sin(2 * np.pi * tt / 1.8)))) < 1e-4
            print("ok")
            """), code=0, needle=""),
        dict(name="one dropped sample interpolated", argv=py(series, f"""
            p = {str(tmp / 'g.npz')!r}
            np.savez(p, time=np.delete(t, 300), theta=np.delete(th, 300))
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                tt, yy = load_series(p)
            assert len(tt) == 800 and "1 dropped sample" in str(w[-1].message)
            print("ok")
            """), code=0, needle=""),
        dict(name="long gap refused", argv=py(series, f"""
            p = {str(tmp / 'lg.npz')!r}
            k = np.r_[0:300, 320:800]
            np.savez(p, time=t[k], theta=th[k]); load_series(p)
            """), code=1, needle="segment longest"),
        dict(name="empty cell", argv=py(series, f"""
            p = {str(tmp / 'e.csv')!r}
            rows = [f"{{float(a)!r}},{{float(b)!r}}" for a, b in zip(t, th)]; rows[9] = f"{{t[9]}},"
            open(p, "w").write("time,theta\\n" + "\\n".join(rows) + "\\n"); load_series(p)
            """), code=1, needle="line 11: empty cell in column theta"),
        dict(name="times 1e300", argv=py(series, f"""
            p = {str(tmp / 'big.npz')!r}; np.savez(p, time=t * 1e300, theta=th); load_series(p)
            """), code=1, needle="too coarse"),
        dict(name="infer_goal grid [5, 6, 7]", argv=py(series, """
            from goalbayes.sim.io import as_demonstration
            from goalbayes.models.goal import infer_goal
            infer_goal(as_demonstration(t, th), grid=[5, 6, 7])
            """), code=1, needle="must lie in [0, pi)"),
        dict(name="infer_goal int64 Trajectory", argv=py(series, """
            import dataclasses
            from goalbayes.sim.io import as_demonstration
            from goalbayes.models.goal import infer_goal
            d = as_demonstration(t, th)
            infer_goal(dataclasses.replace(d, theta=d.theta.round().long()))
            """), code=1, needle="whole numbers"),
        dict(name="importance num_samples 10**9", argv=py(series, """
            from goalbayes.sim.io import as_demonstration
            from goalbayes.models.goal import infer_goal
            infer_goal(as_demonstration(t, th), engine="importance", num_samples=10**9)
            """), code=1, needle="work budget"),
        dict(name="cache entry with altered numbers", argv=py(f"""
            import io, numpy as np, warnings
            from goalbayes.workflow.cache import Cache
            c = Cache({str(tmp / 'cache')!r}); c.put("ns", {{"k": 1}}, {{"x": np.arange(5.0)}})
            p = c.path("ns", {{"k": 1}})
            with np.load(p) as d: a = {{k: d[k] for k in d.files}}
            a["a0"] = a["a0"][:3]; b = io.BytesIO(); np.savez(b, **a); p.write_bytes(b.getvalue())
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                v = c.get_or_compute("ns", {{"k": 1}}, lambda: {{"x": np.arange(5.0)}})
            assert len(v["x"]) == 5 and "content hash" in str(w[-1].message)
            assert c.get("ns", {{"k": 1}})[0]
            print("ok")
            """), code=0, needle=""),
    ]  # fmt: skip


def run_case(case: dict) -> dict:
    watch = case.get("watch")
    before = tree_digest(watch) if watch else None
    env = dict(os.environ, PYTHONPATH=str(ROOT), **case.get("env", {}))
    start = time.perf_counter()
    try:
        res = subprocess.run(
            case["argv"], capture_output=True, text=True, timeout=120, cwd=ROOT, env=env
        )
        rc, err = res.returncode, res.stderr
    except subprocess.TimeoutExpired:
        rc, err = None, "timeout"
    seconds = time.perf_counter() - start
    traceback = "Traceback" in err and case["code"] != 1 or "unexpected" in err
    if case["code"] == 1:  # a Python snippet refusing: the last line is the ValueError
        last = err.strip().splitlines()[-1] if err.strip() else ""
        traceback = not last.startswith(("ValueError", "goalbayes.workflow.config.ConfigError"))
        message_ok = case["needle"] in last and "\n" not in last
    else:
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("note:")]
        message_ok = case["needle"] in err and (
            rc == 0 or (len(lines) == 1 and lines[0].startswith("error: "))
        )
        if case.get("max_err"):
            message_ok &= len(err) < case["max_err"]
    after = tree_digest(watch) if watch else {}
    lost = watch is not None and any(after.get(k) != v for k, v in before.items())
    return {
        "case": case["name"],
        "exit": rc,
        "seconds": round(seconds, 1),
        "crash": rc is not None and rc < 0,
        "hang": rc is None or seconds > 30,
        "traceback": bool(traceback),
        "user_files_lost": bool(lost),
        "silent_garbage": rc != case["code"] or not message_ok,
        "stderr_tail": err.strip()[-300:],
    }


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    with tempfile.TemporaryDirectory() as d:
        rows = [run_case(c) for c in cases(Path(d))]
    for r in rows:
        flags = [
            k for k in ("crash", "hang", "traceback", "user_files_lost", "silent_garbage") if r[k]
        ]
        verdict = " ".join(flags) or "ok"
        print(f"{r['case']:<40} exit {r['exit']!s:>4} {r['seconds']:6.1f} s  {verdict}")
    totals = {
        k: sum(r[k] for r in rows)
        for k in ("crash", "hang", "traceback", "user_files_lost", "silent_garbage")
    }
    totals["cases"] = len(rows)
    totals["max_seconds"] = max(r["seconds"] for r in rows)
    print(json.dumps(totals))
    if out:
        out.write_text(json.dumps({"rows": rows, "totals": totals}, indent=2) + "\n")


if __name__ == "__main__":
    main()
