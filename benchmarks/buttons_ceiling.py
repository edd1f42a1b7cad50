"""Can the detection and internal measures tell a good robot from a bad one? (development seeds)

For each training panel (physics truth of :mod:`thomas.buttons.truth`) it fits visual models of
known quality and scores them on novel panels with the measures of the realistic evaluation
(docs/buttons.md): AP, look-alike AP, log-loss and Brier over each novel panel's reachable patches
S (:func:`thomas.buttons.evaluation.detection_measures`), and H(M), H(M|V), I(M;V) over the
training panel's S (:func:`thomas.buttons.measures.entropy_parts`) with a memory that has pressed
every patch of S once with its true outcome. The learners:

* ``ceiling`` -- :class:`thomas.learning.visual_model.VisualModel` (defaults) fitted on every
  reachable patch of the training panel with its physics truth (``fit``: 20 epochs);
* ``prior`` -- Pr(V = buzzer | p) = 0.5 everywhere (the untrained model; a floor);
* ``shuffled`` -- the ceiling's fit on the same patches with the labels permuted (a floor that
  has learned something, but nothing true);
* ``inverted`` -- fitted on the negated labels (a deliberately bad learner: it has learned the
  opposite of the truth);
* ``online-random-N`` -- the robot's own training schedule (:meth:`ButtonLearner.learn`: after
  every press one ``partial_fit`` epoch over every pressed patch, labelled by the majority of its
  outcomes) on N presses drawn uniformly from S with their true outcomes: what random exploration
  with perfect landing and detection could teach;
* ``online-random-N-view`` -- the same presses, but the feature standardisation is taken over every
  patch of the camera image the robot sees (:meth:`VisualModel.observe`) instead of over the
  pressed patches only (a candidate fix of the saturation);
* ``online-random-N-alpha1`` and ``ceiling-alpha1`` -- as ``online-random-N`` and ``ceiling`` with
  the L2 penalty ``alpha = 1`` instead of the default 0.1 (the other candidate fix: with SGD's
  "optimal" schedule the learning rate is 1 / (alpha (t0 + t)), so alpha sets both the shrinkage
  and the step size).

It also writes the reliability curve (fraction of live patches per bin of predicted
Pr(V = buzzer | p), pooled over the novel panels' S) of each learner, and the share of
predictions saturated at 0 or 1 (closer than :data:`SATURATION` to either).

Run (development panels 2000-2009, novel panels 2100-2119)::

    MUJOCO_GL=egl .venv/bin/python benchmarks/buttons_ceiling.py --out docs/study/buttons-detection

Writes ``ceiling.csv`` (one row per training panel and learner), ``reliability.csv``,
``ceiling.md`` (means with 95 % bootstrap intervals over training panels, paired differences
ceiling minus each other learner and each fix minus the default schedule) and
``reliability.png``; ``--table-only`` rewrites ``ceiling.md`` from the saved tables.
"""

from __future__ import annotations

import argparse
import functools
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from thomas.analysis.paired import paired_difference  # noqa: E402
from thomas.buttons.config import make_doorbell_env  # noqa: E402
from thomas.buttons.evaluation import detection_measures, env_truth, load_novel_panels  # noqa: E402
from thomas.buttons.measures import entropy_parts  # noqa: E402
from thomas.learning.memory import VisuospatialMemory  # noqa: E402
from thomas.learning.visual_model import DEFAULT_L2_PENALTY, VisualModel  # noqa: E402
from thomas.vision.features import patch_features  # noqa: E402

SATURATION = 1e-3
"""A prediction within this of 0 or 1 counts as saturated."""
BINS = np.linspace(0.0, 1.0, 11)
"""Reliability-curve bins of the predicted probability."""
ONLINE_PUSHES = (25, 150)
"""Presses of the ``online-random-N`` learners (checkpoints of the evaluation)."""
RESAMPLES = 10_000
MEASURES = ("ap", "lookalike_ap", "log_loss_bits", "brier", "h_m_given_v_bits", "i_m_v_bits",
            "saturated")
HIGHER_IS_BETTER = {"ap": True, "lookalike_ap": True, "log_loss_bits": False, "brier": False,
                    "h_m_given_v_bits": False, "i_m_v_bits": True, "saturated": False}
FIX_ALPHA = 1.0
"""The L2 penalty of the ``-alpha1`` learners."""
LEARNER_ORDER = ("ceiling", "prior", "shuffled", "inverted", "ceiling-alpha1",
                 *(f"online-random-{n}{variant}" for n in ONLINE_PUSHES
                   for variant in ("", "-view", "-alpha1")))


class Constant:
    """Pr(V = buzzer | p) = ``p`` for every patch."""

    def __init__(self, p: float) -> None:
        self.p = p

    def buzzer(self, features: np.ndarray) -> np.ndarray:
        return np.full(features.shape[0], self.p)


class Fitted:
    """Pr(V = buzzer | p) of a fitted :class:`VisualModel`."""

    def __init__(self, model: VisualModel) -> None:
        self.model = model

    def buzzer(self, features: np.ndarray) -> np.ndarray:
        return self.model.predict_proba(features)[:, list(self.model.classes_).index(1)]


def online_random(features, reachable, live, n_pushes: int, rng, *, view: bool = False,
                  alpha: float = DEFAULT_L2_PENALTY) -> Fitted:
    """The learner's schedule on ``n_pushes`` uniform presses of S with their true outcomes."""
    memory = VisuospatialMemory(features.shape[0])
    model = VisualModel(alpha=alpha, random_state=int(rng.integers(2**31 - 1)))
    if view:
        model.observe(features)
    for patch in rng.choice(reachable, size=n_pushes):
        memory.record(int(patch), int(live[patch]))
        labelled, labels = memory.labels()
        model.partial_fit(features[labelled], labels, classes=[0, 1])
    return Fitted(model)


def learners(features, reachable, live, seed: int) -> dict:
    """Every learner of the module docstring, fitted on one training panel."""
    rng = np.random.default_rng(seed)
    x, y = features[reachable], live[reachable].astype(int)
    out = {"ceiling": Fitted(VisualModel(random_state=seed).fit(x, y)),
           "prior": Constant(0.5),
           "shuffled": Fitted(VisualModel(random_state=seed).fit(x, rng.permutation(y))),
           "inverted": Fitted(VisualModel(random_state=seed).fit(x, 1 - y)),
           "ceiling-alpha1": Fitted(VisualModel(alpha=FIX_ALPHA, random_state=seed).fit(x, y))}
    for n in ONLINE_PUSHES:
        for variant, options in (("", {}), ("-view", {"view": True}), ("-alpha1", {"alpha": FIX_ALPHA})):
            out[f"online-random-{n}{variant}"] = online_random(
                features, reachable, live, n, np.random.default_rng([seed, n]), **options)
    return out


def score(learner, train_features, train_reachable, train_live, novel) -> tuple[dict, np.ndarray]:
    """(measures, (n, 2) array of (prediction, live) over the novel panels' S)."""
    rows, pairs = [], []
    for panel in novel:
        p = learner.buzzer(panel.features)
        rows.append(detection_measures(p, panel.live, panel.lookalike, panel.reachable))
        pairs.append(np.column_stack([p[panel.reachable], panel.live[panel.reachable]]))
    pairs = np.vstack(pairs)
    result = {key: float(np.nanmean([r[key] for r in rows])) for key in rows[0]}
    result["saturated"] = float(np.mean((pairs[:, 0] < SATURATION) | (pairs[:, 0] > 1 - SATURATION)))
    # the training panel's S with every patch pressed once (true outcome)
    visual = learner.buzzer(train_features[train_reachable])
    memory = np.zeros((train_reachable.size, 2))
    memory[np.arange(train_reachable.size), train_live[train_reachable].astype(int)] = 1
    memory = (memory + 1.0) / 3.0  # Laplace smoothing of one press (the memory's default)
    parts = entropy_parts(np.column_stack([1 - visual, visual]), memory)
    result.update(h_m_given_v_bits=parts["h_m_given_v_bits"], i_m_v_bits=parts["i_m_v_bits"],
                  h_m_bits=parts["h_m_bits"])
    return result, pairs


def reliability(pairs: np.ndarray) -> pd.DataFrame:
    """Per bin of predicted probability: patches, mean prediction, fraction live."""
    which = np.clip(np.digitize(pairs[:, 0], BINS[1:-1]), 0, len(BINS) - 2)
    rows = []
    for b in range(len(BINS) - 1):
        inside = which == b
        rows.append({"bin_low": BINS[b], "bin_high": BINS[b + 1], "n": int(inside.sum()),
                     "mean_predicted": float(pairs[inside, 0].mean()) if inside.any() else np.nan,
                     "fraction_live": float(pairs[inside, 1].mean()) if inside.any() else np.nan})
    return pd.DataFrame(rows)


def bootstrap(values, seed: int = 0) -> tuple[float, float, float]:
    values = np.asarray(values, dtype=float)
    means = values[np.random.default_rng(seed).integers(0, values.size, (RESAMPLES, values.size))].mean(axis=1)
    return float(values.mean()), *np.quantile(means, [0.025, 0.975])


def tabulate(frame: pd.DataFrame) -> str:
    learners_seen = [name for name in LEARNER_ORDER if name in set(frame.learner)]
    lines = [f"Training panels: {', '.join(map(str, sorted(frame.panel.unique())))}; mean "
             "[95 % bootstrap interval over training panels].", "",
             "| learner | " + " | ".join(MEASURES) + " |", "|---|" + "---|" * len(MEASURES)]
    for name in learners_seen:
        part = frame[frame.learner == name]
        lines.append(f"| {name} | " + " | ".join("{:.3f} [{:.3f}, {:.3f}]".format(*bootstrap(part[m]))
                                                for m in MEASURES) + " |")
    lines += ["", "Paired by training panel: ceiling minus each other learner (sign flipped where lower "
              "is better, so > 0 = the ceiling is better); mean [95 % bootstrap interval], sign-flip p",
              "", "| ceiling minus | " + " | ".join(MEASURES[:-1]) + " |", "|---|" + "---|" * (len(MEASURES) - 1)]
    wide = {m: frame.pivot_table(index="panel", columns="learner", values=m) for m in MEASURES}
    for name in learners_seen[1:]:
        cells = []
        for m in MEASURES[:-1]:
            sign = 1.0 if HIGHER_IS_BETTER[m] else -1.0
            d = paired_difference(sign * wide[m]["ceiling"], sign * wide[m][name], n_resamples=RESAMPLES)
            cells.append(f"{d.mean:+.3f} [{d.low:+.3f}, {d.high:+.3f}] p={d.p_value:.2g}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Paired by training panel: each fix minus the default schedule at the same presses "
              "(raw differences); mean [95 % bootstrap interval], sign-flip p", "",
              "| learner minus online-random-N | " + " | ".join(MEASURES[:-1]) + " |",
              "|---|" + "---|" * (len(MEASURES) - 1)]
    for n in ONLINE_PUSHES:
        for variant in ("-view", "-alpha1"):
            name, base = f"online-random-{n}{variant}", f"online-random-{n}"
            if name not in learners_seen or base not in learners_seen:
                continue
            cells = []
            for m in MEASURES[:-1]:
                d = paired_difference(wide[m][name], wide[m][base], n_resamples=RESAMPLES)
                cells.append(f"{d.mean:+.3f} [{d.low:+.3f}, {d.high:+.3f}] p={d.p_value:.2g}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reliability_table(curves: pd.DataFrame) -> str:
    """Fraction live (patches) per learner and bin of predicted probability."""
    bins = [f"{low:.1f}-{high:.1f}" for low, high in zip(BINS[:-1], BINS[1:])]
    lines = ["| learner | " + " | ".join(bins) + " |", "|---|" + "---|" * len(bins)]
    for name in LEARNER_ORDER:
        part = curves[curves.learner == name]
        if not part.empty:
            lines.append(f"| {name} | " + " | ".join(
                "--" if r.n == 0 else f"{r.fraction_live:.2f} ({r.n})" for r in part.itertuples()) + " |")
    return "\n".join(lines)


def plot(curves: pd.DataFrame, path: Path) -> None:
    from matplotlib.figure import Figure

    from thomas.io.atomic import FIGURE_DPI, save_figure

    figure = Figure(figsize=(6.0, 4.6), dpi=FIGURE_DPI, layout="constrained")
    ax = figure.subplots()
    ax.plot([0, 1], [0, 1], color="grey", lw=0.8, ls="--")
    for name in LEARNER_ORDER:
        part = curves[(curves.learner == name) & (curves.n > 0)]
        if name in ("prior",) or part.empty:
            continue
        ax.plot(part.mean_predicted, part.fraction_live, marker="o", ms=3, label=name)
    ax.set_xlabel("predicted Pr(V = buzzer | p)")
    ax.set_ylabel("fraction of live patches")
    ax.set_title("reliability over the novel panels' S (pooled)", fontsize=9)
    ax.legend(fontsize=7)
    save_figure(figure, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-panels", type=int, nargs="+", default=list(range(2000, 2010)))
    parser.add_argument("--novel-panels", type=int, nargs="+", default=list(range(2100, 2120)))
    parser.add_argument("--panel-family", default="realistic")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--table-only", action="store_true",
                        help="rewrite ceiling.md from the saved ceiling.csv and reliability.csv")
    args = parser.parse_args()
    if args.table_only:
        frame, curves = pd.read_csv(args.out / "ceiling.csv"), pd.read_csv(args.out / "reliability.csv")
        write_report(args, frame, curves)
        return
    started = time.perf_counter()
    factory = functools.partial(make_doorbell_env, panel_family=args.panel_family)
    novel = load_novel_panels(args.novel_panels, env_factory=factory)
    rows, pooled = [], {}
    for panel in args.train_panels:
        env = factory(panel)
        image, _ = env.reset(seed=panel)
        truth = env_truth(env)
        env.close()
        features = patch_features(np.asarray(image, np.uint8), dtype=np.float64)
        reachable = np.flatnonzero(truth.reachable)
        live = np.asarray(truth.live, bool)
        for name, learner in learners(features, reachable, live, seed=panel).items():
            measures, pairs = score(learner, features, reachable, live, novel)
            rows.append({"panel": panel, "learner": name, **measures})
            pooled.setdefault(name, []).append(pairs)
        print(f"panel {panel}: {time.perf_counter() - started:.0f} s", flush=True)
    frame = pd.DataFrame(rows)
    curves = pd.concat([reliability(np.vstack(p)).assign(learner=name) for name, p in pooled.items()],
                       ignore_index=True)
    args.out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out / "ceiling.csv", index=False)
    curves.to_csv(args.out / "reliability.csv", index=False)
    write_report(args, frame, curves)
    plot(curves, args.out / "reliability.png")
    print(f"total {time.perf_counter() - started:.0f} s")


def write_report(args, frame: pd.DataFrame, curves: pd.DataFrame) -> None:
    """``ceiling.md``: the tables of :func:`tabulate` and the reliability table."""
    text = tabulate(frame)
    (args.out / "ceiling.md").write_text(
        f"Family {args.panel_family}; novel panels {args.novel_panels[0]}-{args.novel_panels[-1]}.\n\n"
        + text + "\n\nReliability (pooled over training and novel panels):\n\n"
        + reliability_table(curves) + "\n")
    print(text)


if __name__ == "__main__":
    main()
