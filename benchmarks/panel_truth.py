"""Benchmark of the physics truth of panels (thomas.buttons.truth.patch_truth), per family.

Run:  MUJOCO_GL=egl .venv/bin/python benchmarks/panel_truth.py [--panels 20] [--first-seed 0]

For ``--panels`` panels of each family (seeds first-seed, first-seed + 1, ...) it builds the
doorbell env, then times ``patch_truth`` (rays through every patch centre, one simulated
finger-pad press per reachable patch) with an empty cache, and the same call again (cached).
The baseline, measured in the same process on the same envs, is one push of the robot's arm
(``env.step`` with a full-depth behaviour): the truth of a panel is reported in seconds and in
arm pushes.  It also prints how many patches are reachable (the proposal's S), live and look-alike.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from thomas.buttons import make_doorbell_env  # noqa: E402
from thomas.buttons.truth import clear_truth_cache, patch_truth  # noqa: E402
from thomas.sim.panel import available_panel_families  # noqa: E402

N_BASELINE_PUSHES = 5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--panels", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    for family in available_panel_families():
        truth_s, cached_s, push_s, counts = [], [], [], []
        for seed in range(args.first_seed, args.first_seed + args.panels):
            env = make_doorbell_env(seed, panel_family=family)
            env.reset(seed=0)
            clear_truth_cache()
            start = time.perf_counter()
            truth = patch_truth(env)
            truth_s.append(time.perf_counter() - start)
            start = time.perf_counter()
            patch_truth(env)
            cached_s.append(time.perf_counter() - start)
            for _ in range(N_BASELINE_PUSHES):
                behaviour = rng.uniform(-1, 1, 4)
                behaviour[3] = 1.0
                start = time.perf_counter()
                env.step(behaviour)
                push_s.append(time.perf_counter() - start)
            counts.append((truth.reachable.sum(), truth.live.sum(), (truth.lookalike & truth.reachable).sum()))
            env.close()
        counts = np.array(counts)
        per_push = float(np.median(push_s))
        print(f"{family}: {args.panels} panels (seeds {args.first_seed}-{args.first_seed + args.panels - 1})")
        print(f"  patch_truth: median {np.median(truth_s):.3f} s per panel (max {np.max(truth_s):.3f} s), "
              f"{np.sum(truth_s):.1f} s for all; cached {np.median(cached_s) * 1e6:.0f} us")
        print(f"  baseline, one arm push: median {per_push * 1e3:.1f} ms -> truth of a panel = "
              f"{np.median(truth_s) / per_push:.1f} arm pushes")
        print(f"  patches per panel: reachable {counts[:, 0].mean():.0f}, live {counts[:, 1].mean():.1f}, "
              f"look-alike in S {counts[:, 2].mean():.1f}")


if __name__ == "__main__":
    main()
