"""The sensor-noise estimate against known truth on held-out seeds (issue 23).

Demonstrations of the default body (G = 0 on even seeds, G = theta_min on odd ones, theta_min
pi/8 and pi/6, 60 s at the body's 0.01-s step, 10 s dropped) recorded at 100 / 50 / 20 Hz with
noise 0-5 mrad and 10- / 12- / 16-bit or no quantisation (noise seed ``s + 700000``);
:func:`~goalbayes.sim.sensor.estimate_sensor` against the truth. Target: within 20 % from
0.5 to 5 mrad; at 0 noise, the noise it reports.

Seeds: 13000-13999 is issue 23's held-out block (docs/seeds.md); the estimator was chosen on
4000-4007, its barrier margin on 4100-4119 (first round: 13000-13019; second: 13100-13119).
Run: ``python -m benchmarks.sensor_estimate_heldout --seeds 13100-13119``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import torch

from goalbayes.sim import EnergyController, Pendulum, simulate
from goalbayes.sim.sensor import Sensor, bits_to_step, estimate_sensor

NOISES = (0.0, 0.5e-3, 1e-3, 2e-3, 5e-3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="13100-13119")
    a, _, b = ap.parse_args().seeds.partition("-")
    torch.set_num_threads(1)
    seeds = range(int(a), int(b or a) + 1)
    print("| rate | bits | " + " | ".join(f"{1e3 * n:g} mrad" for n in NOISES) + " |")
    print("|---|---|" + "---|" * len(NOISES))
    for rate in (100, 50, 20):
        for bits in (None, 16, 12, 10):
            q = 0.0 if bits is None else bits_to_step(bits)
            cells = []
            for noise in NOISES:
                est = []
                for s in seeds:
                    tm = math.pi / 8 if s % 4 < 2 else math.pi / 6
                    goal = 0.0 if s % 2 == 0 else tm
                    traj = simulate(
                        Pendulum(theta_min=tm), EnergyController(goal), duration=70.0,
                        dt=0.01, num_trials=1, seed=s, backend="numba",
                    ).drop(10.0)  # fmt: skip
                    demo = Sensor(1.0 / rate, noise, q).observe(traj, seed=s + 700000)
                    est.append(estimate_sensor(demo).sensor.noise_sd)
                e = np.array(est)
                if noise == 0:
                    cells.append(f"{1e3 * e.mean():.3f} (max {1e3 * e.max():.2f})")
                else:
                    r = e / noise
                    ok = int(np.sum(np.abs(r - 1) <= 0.2))
                    cells.append(f"{r.mean():.3f} [{r.min():.2f}, {r.max():.2f}] {ok}/{len(r)}")
            print(f"| {rate} Hz | {bits or 'float'} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
