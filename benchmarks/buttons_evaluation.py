"""The button-learning evaluation: every strategy over many seeds, mean with 95 % CI.

For each (strategy, seed) it runs :func:`thomas.buttons.run_buttons` and saves the run under
``OUT/runs/<label>-panel<panel>-seed<seed>/``; runs already saved are skipped, so an interrupted
evaluation resumes. ``--panels fixed`` trains every run on panel ``--panel`` (table (a) of
docs/buttons.md: panel 0); ``--panels per-seed`` trains run i on panel seed i (table (b)).
A strategy is given as ``name`` or ``name:key=value,...`` with ``ButtonsConfig`` fields
(e.g. ``uncertainty_then_exploit:switch_threshold_bits=0.05``); ``--landing`` sets the landing
mode of every run unless a strategy spec sets its own. Then it tabulates per strategy, at every
checkpoint (25/50/100/150/200 training pushes):

* exploitation success (25 evaluation pushes, never trained on);
* the fraction of evaluation pushes whose tracked press fell in the patch exploitation chose;
* detection AUC of functional components on the novel panels (mean over panels), over the whole
  image, over the panel's board only, and within buttons (cap vs housing);
* pushes to the first reliable press (median over the runs that reached one, and how many did)
  and, for ``uncertainty_then_exploit``, the push at which it switched;
* paired (same seed) differences against ``random`` and against ``exploitation`` with a Wilcoxon
  signed-rank test (a spec with overrides is paired with the baseline run under the same overrides
  where there is one: ``random:n_refined_candidates=100``).

``--diagnose`` instead writes ``OUT/diagnosis.md``: where each run's training presses landed on its
own panel (cap, housing, plain board), the final visual model's board AUC on the first novel panel
split into caps vs plain board and caps vs housing, and the board AUC that the visual model reaches
when trained on every board patch of the training panel with its true label (the ceiling).

Mean and 95 % CI are Student-t intervals over seeds. The tables are written to ``OUT/table.md``,
the success curves of all strategies to ``OUT/fig6_strategies.png``, one row per run to
``OUT/runs.csv``.

Run: ``MUJOCO_GL=egl .venv/bin/python benchmarks/buttons_evaluation.py --seeds 20 --workers 2
--out runs/buttons-eval``; ``--table-only`` re-tabulates saved runs. One run (200 training +
125 evaluation pushes) takes ~30 s on an idle core, ~75 s on the shared 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from thomas.exploration import available_strategies

CONFIDENCE = 0.95
BASELINE_STRATEGY = "random"
SECOND_BASELINE_STRATEGY = "exploitation"
"""Pure exploitation: the issue's goal also compares the default's board AUC against it."""

_NOVEL_PANELS = None


def _init_worker(novel_seeds, panel_family="classic") -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    global _NOVEL_PANELS
    from functools import partial

    from thomas.buttons import load_novel_panels, make_doorbell_env

    _NOVEL_PANELS = load_novel_panels(novel_seeds, env_factory=partial(make_doorbell_env, panel_family=panel_family))


def parse_strategy(spec: str) -> tuple[str, dict]:
    """``name`` or ``name:key=value,...`` -> (name, ButtonsConfig overrides); values are JSON."""
    name, _, rest = spec.partition(":")
    overrides = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    return name, overrides


def _run_one(job) -> str:
    spec, seed, panel_seed, pushes, landing, out, checkpoints, panel_family = job
    from functools import partial

    from thomas.buttons import ButtonsConfig, make_doorbell_env, run_buttons, save_result

    name, overrides = parse_strategy(spec)
    folder = Path(out) / "runs" / f"{spec.replace(':', '_').replace(',', '_').replace('=', '-')}-panel{panel_seed}-seed{seed}"
    if (folder / "summary.json").exists():
        return f"{folder.name}: kept"
    started = time.perf_counter()
    checkpoints = tuple(c for c in checkpoints if c <= pushes)
    config = ButtonsConfig(**{"landing": landing, **overrides}, strategy=name, n_pushes=pushes,
                           seed=seed, panel_seed=panel_seed, checkpoints=checkpoints,
                           novel_panel_seeds=tuple(p.panel_seed for p in _NOVEL_PANELS),
                           panel_family=panel_family)
    result = run_buttons(config, novel_panels=_NOVEL_PANELS,
                         env_factory=partial(make_doorbell_env, panel_family=panel_family))
    result.summary["wall_s"] = time.perf_counter() - started
    result.summary["label"] = spec
    save_result(result, folder)
    return f"{folder.name}: {result.summary['wall_s']:.0f} s"


def _interval(values) -> tuple[float, float, float, int]:
    values = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=np.float64)
    n = values.size
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    mean = float(values.mean())
    if n == 1:
        return mean, float("nan"), float("nan"), 1
    half = stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1) * values.std(ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half, n


def _fmt(values, percent=False) -> str:
    mean, low, high, n = _interval(values)
    if n == 0:
        return "--"
    scale = 100.0 if percent else 1.0
    digits = 0 if percent else 3
    if not np.isfinite(low):
        return f"{mean * scale:.{digits}f}"
    return f"{mean * scale:.{digits}f} [{low * scale:.{digits}f}, {high * scale:.{digits}f}]"


def _success_figure(frame: pd.DataFrame, out: Path) -> None:
    """Fig. 6 over seeds: mean exploitation success and 95 % CI per training strategy."""
    from thomas.buttons.figures import plot_success_curve, save_figure

    columns = [c for c in frame.columns if c.startswith("success_")]
    long = frame.melt(id_vars=["strategy", "seed"], value_vars=columns, value_name="success_rate")
    long["training_pushes"] = long.variable.str.split("_").str[1].astype(int)
    figure = plot_success_curve(long.dropna(subset=["success_rate"]))
    figure.axes[0].set_title("exploitation success, mean and 95 % CI over seeds")
    save_figure(figure, out / "fig6_strategies.png")


MEASURES = {
    "success": ("success_rate", True, "exploitation success (%)"),
    "landing": ("landing_in_chosen_rate", True, "evaluation pushes landing in the chosen patch (%)"),
    "auc": ("auc_mean", False, "novel-panel AUC, whole image"),
    "auc_board": ("auc_board_mean", False, "novel-panel AUC, panel board only"),
    "auc_in_buttons": ("auc_in_buttons_mean", False, "novel-panel AUC, within buttons (cap vs housing)"),
    "ap": ("ap_mean", False, "novel-panel AP over the reachable patches S (physics truth)"),
    "lookalike_ap": ("lookalike_ap_mean", False, "novel-panel look-alike AP (live vs look-alike patches of S)"),
    "precision_at_k": ("precision_at_k_mean", False, "novel-panel precision@k over S (k = live patches)"),
    "log_loss": ("log_loss_bits_mean", False, "novel-panel log-loss over S (bits per patch)"),
    "brier": ("brier_mean", False, "novel-panel Brier score over S"),
    "h_m_given_v_s": ("h_m_given_v_reachable_bits", False, "H(M|V) over the training panel's S (bits)"),
    "i_m_v_s": ("i_m_v_reachable_bits", False, "I(M;V) over the training panel's S (bits)"),
    "surprise": ("surprise_bits_mean", False, "prequential surprise since the previous checkpoint (bits per push)"),
}
"""Per-checkpoint measure -> (evaluation column, shown in percent, title)."""
PAIRED = (("success", 150), ("landing", 150), ("auc", 200), ("auc_board", 200), ("auc_in_buttons", 200))
"""(measure, checkpoint) pairs compared against random, same seed."""


def load_runs(out: Path) -> pd.DataFrame:
    """One row per saved run: label, seed, panel, and ``<measure>_<checkpoint>`` columns."""
    rows = []
    for folder in sorted((out / "runs").glob("*-seed*")):
        if not (folder / "summary.json").exists():
            continue
        summary = json.loads((folder / "summary.json").read_text())
        evaluation = pd.read_parquet(folder / "evaluation.parquet")
        row = {"strategy": summary.get("label", summary["config_strategy"]), "seed": summary["config_seed"],
               "panel": summary.get("config_panel_seed", 0),
               "first_reliable": summary["pushes_to_first_reliable"],
               "switch_push": summary.get("switch_push"), "wall_s": summary.get("wall_s")}
        for _, checkpoint in evaluation.iterrows():
            for measure, (column, _, _) in MEASURES.items():
                row[f"{measure}_{int(checkpoint.training_pushes)}"] = checkpoint.get(column, np.nan)
        rows.append(row)
    return pd.DataFrame(rows)


def matched_baseline(strategy: str, baseline: str, labels) -> str:
    """The baseline run with the same ``ButtonsConfig`` overrides as ``strategy`` if there is one
    (``x:n_refined_candidates=100`` is paired with ``random:n_refined_candidates=100``), else the
    plain baseline."""
    _, _, overrides = strategy.partition(":")
    matched = f"{baseline}:{overrides}" if overrides else baseline
    return matched if matched in set(labels) and matched != strategy else baseline


def _paired(frame: pd.DataFrame, strategy: str, column: str, baseline: str = BASELINE_STRATEGY) -> str:
    if column not in frame:
        return "--"
    baseline = matched_baseline(strategy, baseline, frame.strategy)
    paired = frame.pivot_table(index="seed", columns="strategy", values=column)
    if not {strategy, baseline} <= set(paired.columns):
        return "--"
    both = paired[[strategy, baseline]].dropna()
    difference = both[strategy] - both[baseline]
    if len(difference) < 2:
        return "--"
    p_value = stats.wilcoxon(difference).pvalue if np.any(difference != 0) else 1.0
    percent = column.split("_")[0] in ("success", "landing")
    return f"{_fmt(difference, percent=percent)}, p = {p_value:.2g}"


def tabulate(out: Path) -> str:
    frame = load_runs(out)
    if frame.empty:
        return "no saved runs"
    frame.to_csv(out / "runs.csv", index=False)
    _success_figure(frame, out)
    checkpoints = sorted({int(c.split("_")[1]) for c in frame.columns if c.startswith("success_")})
    lines = []
    for measure, (_, percent, title) in MEASURES.items():
        header = ["strategy", "runs"] + [f"@{c}" for c in checkpoints]
        lines += [f"**{title}**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for strategy, group in frame.groupby("strategy", sort=True):
            cells = [strategy, str(len(group))]
            cells += [_fmt(group.get(f"{measure}_{c}", pd.Series(dtype=float)), percent=percent)
                      for c in checkpoints]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    header = ["strategy", "first reliable press (median [IQR]; reached)", "switch push (median [range]; switched)"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for strategy, group in frame.groupby("strategy", sort=True):
        reached = group.first_reliable.dropna()
        reliable = (f"{reached.median():.0f} [{reached.quantile(0.25):.0f}, {reached.quantile(0.75):.0f}]; "
                    f"{len(reached)}/{len(group)}") if len(reached) else f"--; 0/{len(group)}"
        switched = group.switch_push.dropna()
        switch = (f"{switched.median():.0f} [{switched.min():.0f}, {switched.max():.0f}]; "
                  f"{len(switched)}/{len(group)}") if len(switched) else "--"
        lines.append(f"| {strategy} | {reliable} | {switch} |")
    lines.append("")
    for baseline in (BASELINE_STRATEGY, SECOND_BASELINE_STRATEGY):
        if baseline not in set(frame.strategy):
            continue
        header = ["strategy"] + [f"{m} @{c} - {baseline}" for m, c in PAIRED]
        lines += [f"Paired differences against {baseline} (same seed; against {baseline} with the same "
                  "settings where such runs exist), mean [95 % CI], Wilcoxon signed-rank p:",
                  "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for strategy in sorted(s for s in set(frame.strategy) if s.partition(":")[0] != baseline):
            lines.append("| " + " | ".join([strategy] + [_paired(frame, strategy, f"{m}_{c}", baseline)
                                                       for m, c in PAIRED]) + " |")
        lines.append("")
    wall = frame.wall_s.dropna()
    if len(wall):
        lines.append("")
        lines.append(f"Wall time per run: median {wall.median():.0f} s ({len(wall)} runs).")
    return "\n".join(lines)


PRESS_CATEGORIES = ("cap", "housing", "board", "off panel", "unseen")
"""Where a training press landed on its own panel (patch level, :class:`thomas.buttons.NovelPanel` masks)."""


def _press_category(patch: int, panel) -> str:
    if patch < 0:
        return "unseen"
    if panel.functional[patch]:
        return "cap"
    if panel.in_buttons[patch]:
        return "housing"
    if panel.on_board is not None and panel.on_board[patch]:
        return "board"
    return "off panel"


def _auc(scores, positive, negative) -> float:
    from sklearn.metrics import roc_auc_score

    if not positive.any() or not negative.any():
        return float("nan")
    keep = positive | negative
    return float(roc_auc_score(positive[keep], scores[keep]))


def diagnose(out: Path) -> str:
    """Why a strategy's board AUC is (not) ahead: where its training presses land on its own
    panel, which distinct patches its visual model was trained on, and the final board AUC on the
    first novel panel split into caps vs plain board and caps vs housing (the final visual model's
    scores of that panel are saved in ``images.npz``; the other novel panels' are not)."""
    from thomas.buttons import load_novel_panels

    from thomas.learning.memory import OUTCOME_BUZZER
    from thomas.learning.visual_model import VisualModel

    frame = load_runs(out)
    folders = {(json.loads((f / "summary.json").read_text()).get("label"), f) for f in
               sorted((out / "runs").glob("*-seed*")) if (f / "summary.json").exists()}
    panels = {p.panel_seed: p for p in load_novel_panels(sorted(set(frame.panel)))}
    rows = []
    novel = novel_all = None
    ceilings = {}
    for label, folder in sorted(folders, key=lambda item: str(item[1])):
        summary = json.loads((folder / "summary.json").read_text())
        if novel is None:
            novel_all = load_novel_panels(summary["config_novel_panel_seeds"])
            novel = novel_all[0]
        panel = panels[summary["config_panel_seed"]]
        if panel.panel_seed not in ceilings:
            # the visual model trained on every board patch of the training panel with its true
            # label (as if every patch had been pressed and labelled right): what the features
            # and the classifier allow, whatever the exploration
            model = VisualModel(random_state=0).fit(panel.features[panel.on_board],
                                                    panel.functional[panel.on_board].astype(int))
            column = int(np.flatnonzero(model.classes_ == OUTCOME_BUZZER)[0])
            ceilings[panel.panel_seed] = float(np.mean([
                _auc(model.predict_proba(n.features)[:, column], n.functional & n.on_board,
                     n.on_board & ~n.functional) for n in novel_all]))
        pushes = pd.read_parquet(folder / "pushes.parquet")
        train = pushes[pushes.phase == "train"]
        categories = [_press_category(int(p), panel) for p in train.observed_patch]
        row = {"strategy": label, "seed": summary["config_seed"]}
        for category in PRESS_CATEGORIES:
            row[f"presses {category}"] = categories.count(category) / len(categories)
        pressed = train.observed_patch[train.observed_patch >= 0].to_numpy()
        distinct = np.unique(pressed)
        for category in PRESS_CATEGORIES[:4]:
            row[f"distinct {category}"] = sum(_press_category(int(p), panel) == category for p in distinct)
        scores = np.load(folder / "images.npz")["novel_buzzer_probability"].reshape(-1)
        caps = novel.functional
        plain_board = novel.on_board & ~novel.in_buttons
        housing = novel.in_buttons & ~novel.functional
        row["novel AUC caps vs plain board"] = _auc(scores, caps, plain_board)
        row["novel AUC caps vs housing"] = _auc(scores, caps, housing)
        row["novel AUC board"] = _auc(scores, caps, novel.on_board & ~caps)
        row["novel housing share of board negatives"] = housing.sum() / (novel.on_board & ~caps).sum()
        row["AUC board @final, all novel panels"] = frame.loc[
            (frame.strategy == label) & (frame.seed == summary["config_seed"]),
            f"auc_board_{summary['final_training_pushes']}"].iloc[0]
        row["ceiling AUC board, all novel panels"] = ceilings[panel.panel_seed]
        rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(out / "diagnosis.csv", index=False)
    lines = [f"Training presses by where they landed on the run's own panel (fraction of pushes), distinct "
             f"pressed patches, and the final visual model on novel panel {novel.panel_seed} "
             f"(mean [95 % CI] over runs):", ""]
    columns = [c for c in table.columns if c not in ("strategy", "seed")]
    lines += ["| strategy | runs | " + " | ".join(columns) + " |", "|" + "---|" * (len(columns) + 2)]
    for strategy, group in table.groupby("strategy", sort=True):
        cells = [_fmt(group[c], percent=c.startswith("presses")) if not c.startswith("distinct")
                 else f"{group[c].mean():.1f}" for c in columns]
        lines.append(f"| {strategy} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--pushes", type=int, default=200)
    parser.add_argument("--strategies", nargs="*", default=None,
                        help="names or name:key=value,... specs (default: every registered strategy)")
    parser.add_argument("--panels", choices=("fixed", "per-seed"), default="fixed",
                        help="fixed: every run on --panel; per-seed: run i on panel seed i")
    parser.add_argument("--panel", type=int, default=0)
    parser.add_argument("--landing", default="point", help="landing mode of every run (point, distribution)")
    parser.add_argument("--panel-family", default="classic", help="panel family of every panel (thomas.sim.panel)")
    parser.add_argument("--novel-panels", type=int, nargs="*", default=None,
                        help="novel panel seeds (default: DEFAULT_NOVEL_PANEL_SEEDS)")
    parser.add_argument("--checkpoints", type=int, nargs="*", default=[25, 50, 100, 150, 200])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("runs/buttons-eval"))
    parser.add_argument("--table-only", action="store_true")
    parser.add_argument("--diagnose", action="store_true",
                        help="only write OUT/diagnosis.md: where training presses land, board AUC split")
    args = parser.parse_args()
    if args.diagnose:
        text = diagnose(args.out)
        (args.out / "diagnosis.md").write_text(text + "\n")
        print(text)
        return
    from thomas.buttons import DEFAULT_NOVEL_PANEL_SEEDS

    strategies = args.strategies or available_strategies()
    if not args.table_only:
        jobs = [(strategy, seed, seed if args.panels == "per-seed" else args.panel, args.pushes,
                 args.landing, str(args.out), tuple(args.checkpoints), args.panel_family)
                for seed in range(args.first_seed, args.first_seed + args.seeds)
                for strategy in strategies]
        context = multiprocessing.get_context("spawn")
        with context.Pool(args.workers, initializer=_init_worker,
                          initargs=(tuple(args.novel_panels or DEFAULT_NOVEL_PANEL_SEEDS),
                                    args.panel_family)) as pool:
            for done, message in enumerate(pool.imap_unordered(_run_one, jobs), start=1):
                print(f"[{done}/{len(jobs)}] {message}", flush=True)
    table = tabulate(args.out)
    (args.out).mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
