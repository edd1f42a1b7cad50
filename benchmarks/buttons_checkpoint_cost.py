"""Benchmark: what a fine checkpoint resolution costs.

One 200-push run of the default strategy on development seed/panel 106, three ways: the protocol's
5 checkpoints x 25 evaluation pushes; a checkpoint every 10 pushes x 25 evaluation pushes; a
checkpoint every 10 pushes without evaluation pushes (the model measures -- novel-panel AUCs,
H(M|V), forward error, switch -- are still recorded). Prints wall and CPU seconds of each.

Run (heavy, ~1.5 min): ``MUJOCO_GL=egl .venv/bin/python
benchmarks/buttons_checkpoint_cost.py``.
"""

from __future__ import annotations

import time

from thomas.buttons import DEFAULT_NOVEL_PANEL_SEEDS, ButtonsConfig, load_novel_panels, run_buttons

SEED = 106
"""A development seed (docs/buttons.md); the panel is the same seed."""
VARIANTS = {
    "default 5 checkpoints x 25 eval": {},
    "every 10 pushes x 25 eval": {"checkpoints": tuple(range(10, 201, 10))},
    "every 10 pushes, no eval pushes": {"checkpoints": tuple(range(10, 201, 10)), "n_eval_pushes": 0},
}


def main() -> None:
    panels = load_novel_panels(DEFAULT_NOVEL_PANEL_SEEDS)
    for name, overrides in VARIANTS.items():
        wall, cpu = time.perf_counter(), time.process_time()
        result = run_buttons(ButtonsConfig(seed=SEED, panel_seed=SEED, n_pushes=200, **overrides),
                             novel_panels=panels)
        print(f"{name}: wall {time.perf_counter() - wall:.1f} s, cpu {time.process_time() - cpu:.1f} s, "
              f"{len(result.evaluation)} checkpoints, {len(result.pushes)} pushes", flush=True)


if __name__ == "__main__":
    main()
