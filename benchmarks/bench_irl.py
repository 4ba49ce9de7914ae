"""MaxEnt IRL on the paper's 4096-tile pendulum MDP (Fig. 13): wall time and iterations.

The demonstration is the goal-failed one (G = 0, theta_min = pi/8, 60 s, first 10 s
dropped, seed 1). Reported: the time to build the MDP (4096 tiles x 9 torques x 32
simulated starts, 3 simulator steps each), the time of one backward + forward pass
(best of several repeats: other load on a shared machine only slows a run down), and
the whole fit (L-BFGS to ``tol``) with its iterations and passes, against the budget
of 20 s from the issue.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import goalbayes.irl as irl
from goalbayes.sim import EnergyController, Pendulum, simulate

BUDGET_S = 20.0


def _best(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark, print a report and return the numbers."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks irl")
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the pass timing")
    args = parser.parse_args([] if argv is None else argv)

    body = Pendulum(theta_min=math.pi / 8)
    demo = simulate(body, EnergyController(0.0), duration=60.0, seed=1).drop(10.0)

    start = time.perf_counter()
    acts = irl.default_actions(demo.torque.numpy(), 9)
    mdp = irl.build_pendulum_mdp(body, acts, every=3, samples_per_tile=32, seed=0)
    build_s = time.perf_counter() - start

    horizon = 60
    rng = np.random.default_rng(0)
    reward = rng.normal(size=mdp.num_states)
    initial = np.full(mdp.num_states, 1.0 / mdp.num_states)

    def one_pass() -> None:
        policy, _ = irl.soft_backward_pass(mdp, reward, horizon)
        irl.forward_visitation(mdp, policy, initial)

    pass_s = _best(one_pass, args.repeats)

    start = time.perf_counter()
    res = irl.fit_maxent_irl(demo, mdp=mdp, horizon=horizon)
    fit_s = time.perf_counter() - start
    best = res.argmax()

    out = {
        "num_states": mdp.num_states,
        "num_actions": mdp.num_actions,
        "transitions_nnz": int(mdp.transitions.nnz),
        "horizon": horizon,
        "num_windows": res.num_windows,
        "build_mdp_s": round(build_s, 3),
        "pass_s": round(pass_s, 4),
        "fit_s": round(fit_s, 3),
        "fit_plus_build_s": round(fit_s + build_s, 3),
        "budget_s": BUDGET_S,
        "fraction_of_budget": round((fit_s + build_s) / BUDGET_S, 3),
        "n_iter": res.n_iter,
        "n_evals": res.fit.n_evals,
        "converged": res.converged,
        "residual": res.residual,
        "tol": res.tol,
        "feature_mismatch": res.feature_mismatch,
        "argmax_tile": list(best["tile"]),
        "argmax_angle": best["angle"],
        "argmax_velocity": best["velocity"],
    }
    print(
        f"MDP: {mdp.num_states} tiles x {mdp.num_actions} torques, {mdp.transitions.nnz} "
        f"transition entries, built in {build_s:.2f} s"
    )
    print(f"one backward + forward pass (H = {horizon}): {pass_s * 1e3:.1f} ms")
    print(
        f"fit: {fit_s:.2f} s, {res.n_iter} L-BFGS iterations, {res.fit.n_evals} passes, "
        f"converged={res.converged} (|g|_1 = {res.residual:.2e} <= {res.tol:g}); "
        f"build + fit = {fit_s + build_s:.2f} s of the {BUDGET_S:g}-s budget"
    )
    print(
        f"argmax tile {best['tile']} at ({best['angle']:.3f}, {best['velocity']:.3f}); "
        f"frequency mismatch |f_emp - E f|_1 / H = {res.feature_mismatch:.3f}"
    )
    return out


if __name__ == "__main__":
    main()
