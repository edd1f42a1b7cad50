"""How far self-detection is from its limit: thomas against the ideal observer, same recordings.

Per babbling design (the scenario families of ``benchmarks/selfdetect_lawfree.py``: 5-6 joint
arms, a hand, other robots on their own schedules, an agent, static and drifting markers,
dropouts), N recordings; on each, ``SelfDetector`` with each test in ``--tests`` (no law given
to ``gap-permutation``) and the ideal observer of :mod:`thomas.selfdetect.ideal_observer` (which
knows the delay, the reach timing and the movement rates). Reported per family and test: median
``decided_at_s`` of the self features (a feature never declared counts as infinitely late) for
thomas and for the ideal observer, their ratio, the same for the base-link marker ``arm0`` and the
hand, the median number of commands issued by the decision, the ideal observer's decisions
delayed to the gap-permutation test's block ends (what deciding only at block ends costs by
itself), and false selves of the ideal observer (a check on its calibration; it is not a valid
test).

Seeds: development seeds start at 0, evaluation seeds (fixed before any result was seen) at
100000.

Run:  .venv/bin/python benchmarks/selfdetect_ideal.py --recordings 8 --first-seed 100000
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

from selfdetect_lawfree import detector_for, recording_for  # noqa: E402

from thomas.selfdetect.gap_permutation import (  # noqa: E402
    DEFAULT_BLOCK_GAPS as BLOCK_GAPS,
    DEFAULT_FIRST_BLOCK_GAPS as FIRST_BLOCK_GAPS,
)
from thomas.selfdetect.ideal_observer import ideal_decisions  # noqa: E402


def at_block_end(decided_s: float, deciding_command: float, command_times: np.ndarray) -> float:
    """The ideal decision delayed to the first gap-permutation block end at or after its
    command (blocks end at commands 1, 6, 11, ... counted from 0), keeping its wait after it."""
    if not math.isfinite(decided_s):
        return math.inf
    last = int(deciding_command) - 1  # index of the command whose window decided
    end = FIRST_BLOCK_GAPS if last <= FIRST_BLOCK_GAPS else \
        FIRST_BLOCK_GAPS + BLOCK_GAPS * math.ceil((last - FIRST_BLOCK_GAPS) / BLOCK_GAPS)
    if end >= command_times.size:
        return math.inf
    return float(command_times[end] + (decided_s - command_times[last]))


def rows_for(seed: int, babbling: str, tests) -> list[dict]:
    recording = recording_for(seed, babbling)
    ideal = ideal_decisions(recording).set_index("feature")
    command_times = np.unique(recording.commands["t"].to_numpy())
    rows = []
    for test in tests:
        detector = detector_for(test, recording, joints=False)
        detector.fit(recording.commands, recording.tracks)
        for r in detector.results_:
            if not recording.is_self[r.feature]:
                continue
            own = ideal.loc[r.feature]
            rows.append({
                "babbling": babbling, "seed": seed, "test": test, "feature": r.feature,
                "thomas_s": r.decided_at_s if r.self else math.inf,
                "thomas_commands": r.n_commands_at_decision if r.self else math.inf,
                "ideal_s": own["decided_at_s"] if own["declared"] else math.inf,
                "ideal_commands": own["n_commands_at_decision"] if own["declared"] else math.inf,
                "ideal_blocks_s": at_block_end(own["decided_at_s"] if own["declared"] else math.inf,
                                               own["deciding_command"], command_times),
            })
    false_selves = int((ideal["declared"] & ~ideal["is_self"]).sum())
    rows.append({"babbling": babbling, "seed": seed, "test": "_ideal_false", "feature": "",
                 "thomas_s": float(false_selves), "thomas_commands": float((~ideal["is_self"]).sum()),
                 "ideal_s": 0.0, "ideal_commands": 0.0, "ideal_blocks_s": 0.0})
    return rows


def summarise(frame: pd.DataFrame) -> pd.DataFrame:
    out = []
    checks = frame[frame["test"] == "_ideal_false"]
    for (babbling, test), group in frame[frame["test"] != "_ideal_false"].groupby(["babbling", "test"], sort=False):
        def median(column, rows=group):
            return float(np.median(rows[column].astype(float)))
        base = group[group["feature"] == "arm0"]
        hand = group[group["feature"].str.startswith("hand")]
        family = checks[checks["babbling"] == babbling]
        out.append({
            "babbling": babbling, "test": test, "self features": len(group),
            "thomas median s": median("thomas_s"), "ideal median s": median("ideal_s"),
            "ratio": median("thomas_s") / median("ideal_s"),
            "ideal at block ends s": median("ideal_blocks_s"),
            "arm0 ratio": median("thomas_s", base) / median("ideal_s", base),
            "hand ratio": median("thomas_s", hand) / median("ideal_s", hand),
            "thomas commands": median("thomas_commands"), "ideal commands": median("ideal_commands"),
            "ideal false selves": f"{int(family['thomas_s'].sum())}/{int(family['thomas_commands'].sum())}",
        })
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=8, help="recordings per babbling design")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--babbling", default="single,all,subset")
    parser.add_argument("--tests", default="gap-permutation")
    parser.add_argument("--out", default=None, help="CSV of the per-feature rows")
    args = parser.parse_args()
    tests = [t for t in args.tests.split(",") if t]
    rows = []
    for babbling in [b for b in args.babbling.split(",") if b]:
        for seed in range(args.first_seed, args.first_seed + args.recordings):
            rows.extend(rows_for(seed, babbling, tests))
    frame = pd.DataFrame(rows)
    if args.out:
        frame.to_csv(args.out, index=False)
    print(f"{args.recordings} recordings per design, seeds {args.first_seed}..")
    print(summarise(frame).to_string(index=False, float_format=lambda v: f"{v:.2f}"))


if __name__ == "__main__":
    main()
