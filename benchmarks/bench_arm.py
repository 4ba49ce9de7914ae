"""Two-link arm simulator throughput: the arm completion grid, batched against one at a time.

Reports arm-steps per second (one step of one trajectory: an RK4 step, the controller and
the wall) of :func:`goalbayes.sim.simulate` of the arm for one trajectory, for the 12-goal x
8-trial candidate grid of ``arm_completion`` and for 12 x 32, and the speed-up of the
batched grid over simulating its trajectories one call each, timed in the same run (best
of several repeats: other load on a shared machine only slows a run down).
"""

from __future__ import annotations

import torch

from benchmarks.bench_pendulum import _best_time
from goalbayes.sim import ReachController, TwoLinkArm, simulate


def main(argv: list[str] | None = None) -> dict:
    arm = TwoLinkArm()
    goals = arm.default_goals()
    duration = 5.0
    steps = int(round(duration / arm.dt)) - 1

    def grid(trials: int):
        return simulate(arm, ReachController(goal=goals), duration=duration, num_trials=trials)

    def one_at_a_time():
        for g in goals.tolist()[:3]:
            for j in range(8):
                simulate(arm, ReachController(goal=g), duration=duration, first_trial=j)

    single = steps / _best_time(lambda: simulate(arm, ReachController(), duration=duration), 3)
    rates = {t: goals.numel() * t * steps / _best_time(lambda t=t: grid(t), 3) for t in (8, 32)}
    loop = 3 * 8 * steps / _best_time(one_at_a_time, 2)
    batch = grid(8)
    loop_traj = simulate(
        arm, ReachController(goal=float(goals[5])), duration=duration, num_trials=8
    )
    result = {
        "steps_per_trajectory": steps,
        "single_steps_per_s": single,
        "grid_12x8_steps_per_s": rates[8],
        "grid_12x32_steps_per_s": rates[32],
        "one_call_each_steps_per_s": loop,
        "grid_12x8_vs_one_call_each": rates[8] / loop,
        "batch_equals_loop": bool(torch.equal(batch.q[5], loop_traj.q)),
    }
    for k, v in result.items():
        print(f"{k:>32}: {v:.4g}" if isinstance(v, float) else f"{k:>32}: {v}")
    return result


if __name__ == "__main__":
    main()
