"""Simulator throughput: 19 goals x 20 trials x 6000 steps (the Fig. 10 grid of one condition).

Reports pendulum-steps per second for the eager and the compiled torch backends and their
ratio to a plain per-trajectory numpy loop of the same equations, timed in the same run.
The backends' one-off compilation (first call) is timed separately and excluded from their
rates. Every rate is the best of several repeats, because other load on a shared 2-core
machine only ever slows a run down.
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch

from goalbayes.sim import EnergyController, Pendulum, simulate


def python_loop(theta0: float, goal: float, noise: np.ndarray, theta_min: float, dt: float):
    """A strong baseline: one trajectory, one step at a time on Python floats (``math``)."""
    m = l_ = 1.0
    g = 9.8
    mgl, ml2 = m * g * l_, m * l_ * l_
    target = mgl * (math.cos(goal) - 1.0)
    th, om = theta0, 0.0
    out = np.empty(noise.size + 1)
    out[0] = th
    for i, eps in enumerate(noise):
        energy = 0.5 * ml2 * om * om + mgl * (math.cos(th) - 1.0)
        torque = (target - energy) * om
        om = om + dt * (mgl * math.sin(th) + torque + eps) / ml2
        new = th + dt * om
        wrapped = (new + math.pi) % (2 * math.pi) - math.pi
        if abs(wrapped) < theta_min:
            side = 1.0 if (th + math.pi) % (2 * math.pi) - math.pi >= 0 else -1.0
            new, om = new - wrapped + side * theta_min, 0.0
        th = new
        out[i + 1] = th
    return out


def numpy_loop(theta0: float, goal: float, noise: np.ndarray, theta_min: float, dt: float):
    """The issue's baseline: one trajectory at a time, each step in numpy (0-d arrays)."""
    mgl, ml2 = np.float64(9.8), np.float64(1.0)
    target = mgl * (np.cos(goal) - 1.0)
    th, om = np.float64(theta0), np.float64(0.0)
    out = np.empty(noise.size + 1)
    out[0] = th
    for i in range(noise.size):
        energy = 0.5 * ml2 * om * om + mgl * (np.cos(th) - 1.0)
        torque = (target - energy) * om
        om = om + dt * (mgl * np.sin(th) + torque + noise[i]) / ml2
        new = th + dt * om
        wrapped = np.remainder(new + np.pi, 2 * np.pi) - np.pi
        if np.abs(wrapped) < theta_min:
            side = 1.0 if np.remainder(th + np.pi, 2 * np.pi) - np.pi >= 0 else -1.0
            new, om = new - wrapped + side * theta_min, np.float64(0.0)
        th = new
        out[i + 1] = th
    return out


def _best_time(fn, repeats: int) -> float:
    """Best of ``repeats`` wall times: the least disturbed by other load on the machine."""
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _loop_rate(fn, first_thetas, goals, steps, dt, count=3, repeats=3) -> float:
    noise = np.random.default_rng(0).normal(size=(count, steps - 1))

    def run():
        for j in range(count):
            fn(float(first_thetas[j]), float(goals[j]), noise[j], math.pi / 8, dt)

    return count * (steps - 1) / _best_time(run, repeats)


def main(argv: list[str] | None = None) -> dict:
    goals = torch.linspace(0.0, 0.9, 19)
    trials, steps, dt = 20, 6000, 0.01
    body = Pendulum(theta_min=math.pi / 8)
    ctrl = EnergyController(goals)
    n_steps = goals.numel() * trials * (steps - 1)

    def sim(backend: str, duration: float = steps * dt):
        return simulate(body, ctrl, duration=duration, num_trials=trials, seed=0, backend=backend)

    eager = sim("eager")
    first = eager.theta[:, 0, 0]
    numpy_rate = _loop_rate(numpy_loop, first, goals, steps, dt)
    python_rate = _loop_rate(python_loop, first, goals, steps, dt)
    compile_s = {b: _best_time(lambda b=b: sim(b, 1.0), 1) for b in ("numba", "compiled")}
    rates = {
        b: n_steps / _best_time(lambda b=b: sim(b), 5 if b == "numba" else 3)
        for b in ("eager", "numba", "compiled")
    }
    fast, comp = sim("numba"), sim("compiled", 2.0)

    result = {
        "grid": [19, trials, steps],
        "numpy_loop_steps_per_s": numpy_rate,
        "python_loop_steps_per_s": python_rate,
        **{f"{k}_steps_per_s": v for k, v in rates.items()},
        **{f"{k}_vs_numpy_loop": v / numpy_rate for k, v in rates.items()},
        **{f"{k}_vs_python_loop": v / python_rate for k, v in rates.items()},
        "first_call_s_compiled": compile_s["compiled"],
        "first_call_s_numba": compile_s["numba"],
        "max_abs_diff_numba_vs_eager_60s": float((fast.theta - eager.theta).abs().max()),
        "max_abs_diff_compiled_vs_eager_2s": float(
            (comp.theta[..., :200] - eager.theta[..., :200]).abs().max()
        ),
    }
    for k, v in result.items():
        print(f"{k:>40}: {v:.4g}" if isinstance(v, float) else f"{k:>40}: {v}")
    return result


if __name__ == "__main__":
    main()
