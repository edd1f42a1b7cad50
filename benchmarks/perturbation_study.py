"""The registered self-detection control-parameter experiment: sweeps, then the flag analysis.

Runs (resumably, local process pool) the two experiments registered in
``docs/research-question.md`` ("Registered experiment: a control parameter and perturbations in
self-detection") and writes the study folder::

    python benchmarks/perturbation_study.py --workers 2            # sweeps + analysis
    python benchmarks/perturbation_study.py --analyse-only         # analysis of recorded runs

Sweeps go to ``runs/perturbation/{sweep,move,delay}`` (git-ignored); the analysis
(:func:`thomas.analysis.control_study.analyse_control_study`) writes ``flags.csv``, the per-run
tables, ``report.md`` and figures to ``docs/study/selfdetect-control``. The analysis alone, from
the command line::

    thomas phase control-study runs/perturbation/sweep runs/perturbation/move \\
        runs/perturbation/delay --out docs/study/selfdetect-control

The same runs from the command line (spelled differently -- e.g. ``memory=window`` explicit --
so their config ids may differ from the script's)::

    thomas sweep run selfdetect_coupling_sweep --out runs/cli/sweep --seeds 30 \\
        --grid window_s=20.0,40.0,60.0
    thomas sweep run selfdetect_coupling_sweep --out runs/cli/sweep-cumulative --seeds 30 \\
        --set memory=cumulative
    thomas sweep run selfdetect_move --out runs/cli/move --seeds 30 \\
        --grid coupling=0.0,0.2,0.3,0.5,0.7,1.0 --grid memory=window,cumulative
    thomas sweep run selfdetect_move --out runs/cli/delay --seeds 30 \\
        --set perturbation=delay --grid coupling=0.5,1.0
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EVALUATION_SEEDS = 30
"""Seeds 0-29 (registered); development seeds were 1000-1019."""
WINDOWS_S = [20.0, 40.0, 60.0]
COUPLINGS = [0.0, 0.2, 0.3, 0.5, 0.7, 1.0]
DELAY_COUPLINGS = [0.5, 1.0]


def specs(n_seeds: int):
    """The three sweeps of the registered experiment, by folder name."""
    from thomas.experiments.sweep import SweepSpec

    seeds = list(range(n_seeds))
    return {
        "sweep": SweepSpec("selfdetect_coupling_sweep",
                           [{"window_s": w} for w in WINDOWS_S] + [{"memory": "cumulative"}],
                           seeds),
        "move": SweepSpec("selfdetect_move",
                          [{"coupling": q} for q in COUPLINGS]
                          + [{"coupling": q, "memory": "cumulative"} for q in COUPLINGS], seeds),
        "delay": SweepSpec.grid("selfdetect_move", base={"perturbation": "delay"},
                                grid={"coupling": DELAY_COUPLINGS}, seeds=seeds),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "perturbation")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "study" / "selfdetect-control")
    parser.add_argument("--seeds", type=int, default=EVALUATION_SEEDS)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--analyse-only", action="store_true")
    args = parser.parse_args()

    from thomas.experiments.sweep import collect_results, run_sweep

    tables = {}
    for name, spec in specs(args.seeds).items():
        folder = args.runs / name
        if not args.analyse_only:
            start = time.perf_counter()
            result = run_sweep(spec, folder, workers=args.workers)
            print(f"{name}: {result.n_completed} runs recorded, {result.n_skipped} already there, "
                  f"{len(result.failures)} failed, {time.perf_counter() - start:.0f} s", flush=True)
        tables[name] = collect_results(folder)

    from thomas.analysis.control_study import write_control_study
    from thomas.experiments.control_flags import analyse_selfdetect_control_study

    start = time.perf_counter()
    study = analyse_selfdetect_control_study(tables["sweep"], tables["move"], tables["delay"], seed=0)
    write_control_study(study, args.out)
    print(f"analysis: {time.perf_counter() - start:.0f} s -> {args.out}")
    print(study.flags.to_string(index=False))


if __name__ == "__main__":
    main()
