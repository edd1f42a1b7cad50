"""Mutation testing of a subpackage: do its tests fail when its code is subtly wrong?

A small AST mutator (no third-party tool): each *mutant* changes one thing in one module of
``src/thomas/<package>/`` -- an arithmetic operator (``+`` <-> ``-``, ``*`` <-> ``/``, ``//`` ->
``/``, ``**`` -> ``*``), a comparison (``<`` <-> ``<=``, ``>`` <-> ``>=``, ``==`` <-> ``!=``,
``is`` <-> ``is not``, ``in`` <-> ``not in``), ``and`` <-> ``or``, a dropped ``not`` or unary
minus, a negated ``if`` / conditional-expression test, ``True`` <-> ``False``, an integer
``k`` -> ``k + 1`` or a float ``x`` -> ``2 x`` (``0.0`` -> ``1.0``).  Docstrings, annotations,
decorators, f-strings, ``raise`` statements (error messages) and ``__all__`` are left alone.

The mutants run in a throw-away copy of the repository at ``--ref`` (``git archive``; the working
tree is never touched, so other work in it is safe), one at a time, each against the test files
of the package that mention the mutated module (``-x``, ``-m "not slow"``, a timeout of 3x the
unmutated run + 20 s).  A mutant is *killed* when the tests fail or time out, *survives* when
they pass.  Mutants are drawn in a seeded random order until ``--minutes`` run out, so the
score is an unbiased estimate over all mutants of the package; the survivors are listed for a
reader to judge (some are equivalent: the change cannot alter behaviour).

Run (heavy: minutes of CPU; one package at a time, under the project's heavy-job lock):

    flock /tmp/thomas-heavy.lock .venv/bin/python benchmarks/mutation.py information --minutes 10 \\
        --out runs/mutation/information.json

Output: a JSON report (every mutant run, with its outcome) and, on stdout, the score and the
survivors as Markdown.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Test files of each package (globs relative to the repository root).
PACKAGE_TESTS = {
    "information": ["tests/information/test_*.py"],
    "exploration": ["tests/exploration/test_strategies.py"],
    "selfdetect": ["tests/selfdetect/test_*.py", "tests/cli/test_selfdetect.py"],
}
#: Timeout of one mutant's test run: this many times the unmutated run, plus TIMEOUT_SLACK_S.
TIMEOUT_FACTOR = 3.0
TIMEOUT_SLACK_S = 20.0

_BINARY_SWAPS = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.FloorDiv: ast.Div,
                 ast.Pow: ast.Mult, ast.BitAnd: ast.BitOr, ast.BitOr: ast.BitAnd, ast.LShift: ast.RShift,
                 ast.RShift: ast.LShift}
_COMPARE_SWAPS = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
                  ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn, ast.NotIn: ast.In}
_BOOL_SWAPS = {ast.And: ast.Or, ast.Or: ast.And}
#: Length of the code snippets in the report.
SNIPPET_CHARS = 90


def _short(node: ast.AST) -> str:
    text = " ".join(ast.unparse(node).split())
    return text if len(text) <= SNIPPET_CHARS else text[:SNIPPET_CHARS - 3] + "..."


def _protected(tree: ast.Module) -> set[int]:
    """ids of the nodes no mutant may touch (docstrings, annotations, decorators, ...)."""
    roots: list[ast.AST] = []
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            roots.append(body[0])
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            roots += node.decorator_list
            if node.returns is not None:
                roots.append(node.returns)
        if isinstance(node, ast.ClassDef):
            roots += node.decorator_list
        if isinstance(node, ast.arg) and node.annotation is not None:
            roots.append(node.annotation)
        if isinstance(node, ast.AnnAssign):
            roots.append(node.annotation)
        if isinstance(node, ast.JoinedStr | ast.Raise):
            roots.append(node)
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            roots.append(node)
    return {id(n) for root in roots for n in ast.walk(root)}


class _Mutator(ast.NodeTransformer):
    """Counts mutation sites in a fixed visiting order; applies the ``target``-th (-1: none)."""

    def __init__(self, tree: ast.Module, target: int = -1) -> None:
        self.protected = _protected(tree)
        self.target = target
        self.count = 0
        self.sites: list[tuple[int, str]] = []  # (line, description) per site
        self.applied: tuple[int, str] | None = None

    def _candidates(self, node: ast.AST):
        if isinstance(node, ast.BinOp | ast.AugAssign) and type(node.op) in _BINARY_SWAPS:
            def swap(node=node):
                new = ast.BinOp(node.left, _BINARY_SWAPS[type(node.op)](), node.right) \
                    if isinstance(node, ast.BinOp) else ast.AugAssign(node.target, _BINARY_SWAPS[type(node.op)](),
                                                                      node.value)
                return new
            yield swap
        elif isinstance(node, ast.Compare):
            for k, op in enumerate(node.ops):
                if type(op) in _COMPARE_SWAPS:
                    def swap(node=node, k=k):
                        ops = list(node.ops)
                        ops[k] = _COMPARE_SWAPS[type(ops[k])]()
                        return ast.Compare(node.left, ops, node.comparators)
                    yield swap
        elif isinstance(node, ast.BoolOp):
            yield lambda node=node: ast.BoolOp(_BOOL_SWAPS[type(node.op)](), node.values)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not | ast.USub):
            if not (isinstance(node.op, ast.USub) and isinstance(node.operand, ast.Constant)):
                yield lambda node=node: node.operand
        elif isinstance(node, ast.If | ast.IfExp | ast.While):
            def negate(node=node):
                new = type(node)(**{f: getattr(node, f) for f in node._fields})
                new.test = ast.UnaryOp(ast.Not(), node.test)
                return new
            yield negate
        elif isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool):
                yield lambda: ast.Constant(not value)
            elif isinstance(value, int):
                yield lambda: ast.Constant(value + 1)
            elif isinstance(value, float):
                yield lambda: ast.Constant(2.0 * value if value != 0.0 else 1.0)

    def visit(self, node: ast.AST):
        if id(node) not in self.protected:
            for make in self._candidates(node):
                index = self.count
                self.count += 1
                if self.target < 0 or index == self.target:
                    new = make()
                    if not hasattr(new, "lineno"):  # a fresh node (a kept child has its own place)
                        ast.copy_location(new, node)
                    ast.fix_missing_locations(new)
                    shown_old, shown_new = node, new
                    if isinstance(node, ast.If | ast.While | ast.IfExp):
                        shown_old, shown_new = node.test, new.test
                    description = f"{_short(shown_old)}  ->  {_short(shown_new)}"
                    if self.target < 0:
                        self.sites.append((node.lineno, description))
                    else:
                        self.applied = (node.lineno, description)
                        return new
        return self.generic_visit(node)


def mutation_sites(source: str) -> list[tuple[int, str]]:
    """(line, description) of every mutant of a module's source, in mutant-index order."""
    tree = ast.parse(source)
    mutator = _Mutator(tree)
    mutator.visit(tree)
    return mutator.sites


def mutant_source(source: str, index: int) -> tuple[str, int, str]:
    """The source of mutant ``index``, its line and description."""
    tree = ast.parse(source)
    mutator = _Mutator(tree, index)
    tree = mutator.visit(tree)
    if mutator.applied is None:
        raise IndexError(f"no mutant {index}")
    return ast.unparse(ast.fix_missing_locations(tree)), *mutator.applied


@dataclass
class MutantRun:
    module: str
    index: int
    line: int
    description: str
    outcome: str  # "killed", "timeout", "survived", "invalid"
    seconds: float


def _run_tests(work: Path, tests: list[str], timeout_s: float) -> tuple[str, float]:
    env = dict(os.environ, PYTHONPATH=str(work / "src"), PYTHONDONTWRITEBYTECODE="1", CI="true",
               MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), NUMBA_CACHE_DIR=str(work / ".numba-cache"))
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-m", "not slow", "-p", "no:cacheprovider",
               "-o", "addopts=", *tests]
    started = time.perf_counter()
    try:
        result = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - started
    return ("survived" if result.returncode == 0 else "killed"), time.perf_counter() - started


def _relevant_tests(module: str, tests: list[str], work: Path) -> list[str]:
    """The package's test files that mention the module (all of them if none does)."""
    stem = Path(module).stem
    pattern = re.compile(rf"\b{re.escape(stem)}\b")
    chosen = [t for t in tests if pattern.search((work / t).read_text(encoding="utf-8"))]
    return chosen or tests


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("package", choices=sorted(PACKAGE_TESTS))
    parser.add_argument("--minutes", type=float, default=10.0, help="stop starting mutants after this")
    parser.add_argument("--seed", type=int, default=0, help="order in which mutants are drawn")
    parser.add_argument("--ref", default="HEAD", help="git revision to mutate (default HEAD)")
    parser.add_argument("--modules", nargs="*", default=None, help="module files to mutate (default: all)")
    parser.add_argument("--out", default=None, help="JSON report")
    args = parser.parse_args()

    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="thomas-mutation-") as folder:
        work = Path(folder)
        commit = subprocess.run(["git", "rev-parse", args.ref], cwd=ROOT, capture_output=True, text=True,
                                check=True).stdout.strip()
        archive = subprocess.run(["git", "archive", commit], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(work)], input=archive, check=True)
        tests = sorted({str(p.relative_to(work)) for g in PACKAGE_TESTS[args.package] for p in work.glob(g)})
        modules = sorted(str(p.relative_to(work)) for p in (work / "src" / "thomas" / args.package).glob("*.py")
                         if p.name != "__init__.py")
        if args.modules:
            modules = [m for m in modules if Path(m).name in set(args.modules) or m in set(args.modules)]
        # Every module of the package is run as ast.unparse gives it back (the form mutants take),
        # so a mutant is never killed by the round trip itself: the baseline runs on this form too.
        # Sites and mutants come from the original text (so lines are the repository's), every
        # module is written back as ast.unparse gives it (the same tree).
        originals = {m: (work / m).read_text(encoding="utf-8") for m in modules}
        sources = {m: ast.unparse(ast.parse(text)) for m, text in originals.items()}
        for module, text in sources.items():
            (work / module).write_text(text, encoding="utf-8")
        sites = {m: mutation_sites(text) for m, text in originals.items()}
        baseline: dict[tuple[str, ...], float] = {}
        for module in modules:
            key = tuple(_relevant_tests(module, tests, work))
            if key not in baseline:
                outcome, seconds = _run_tests(work, list(key), timeout_s=3600.0)
                if outcome != "survived":
                    sys.exit(f"the unmutated tests fail ({' '.join(key)}): fix them before mutation testing")
                baseline[key] = seconds
        order = [(m, i) for m in modules for i in range(len(sites[m]))]
        random.Random(args.seed).shuffle(order)
        runs: list[MutantRun] = []
        deadline = started + 60.0 * args.minutes
        for module, index in order:
            if time.perf_counter() > deadline:
                break
            key = tuple(_relevant_tests(module, tests, work))
            path = work / module
            try:
                text, line, description = mutant_source(originals[module], index)
                compile(text, module, "exec")
            except (SyntaxError, ValueError, IndexError):
                runs.append(MutantRun(module, index, sites[module][index][0], sites[module][index][1], "invalid", 0.0))
                continue
            path.write_text(text, encoding="utf-8")
            try:
                outcome, seconds = _run_tests(work, list(key), TIMEOUT_FACTOR * baseline[key] + TIMEOUT_SLACK_S)
            finally:
                path.write_text(sources[module], encoding="utf-8")
            runs.append(MutantRun(module, index, line, description, outcome, round(seconds, 2)))
            print(f"[{len(runs)}] {outcome:8s} {module}:{line}  {description}", file=sys.stderr, flush=True)

    valid = [r for r in runs if r.outcome != "invalid"]
    killed = sum(r.outcome in ("killed", "timeout") for r in valid)
    total = sum(len(s) for s in sites.values())
    report = {
        "package": args.package, "ref": args.ref, "commit": commit, "seed": args.seed, "minutes": args.minutes,
        "tests": tests, "baseline_s": {" ".join(k): round(v, 2) for k, v in baseline.items()},
        "mutants_total": total, "mutants_run": len(valid), "killed": killed,
        "score": killed / len(valid) if valid else None,
        "per_module": {m: {"sites": len(sites[m]), "run": sum(r.module == m for r in valid),
                           "killed": sum(r.module == m and r.outcome != "survived" for r in valid)}
                       for m in modules},
        "runs": [asdict(r) for r in runs],
    }
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    score = "n/a" if report["score"] is None else f"{report['score']:.3f}"
    print(f"## Mutation score, thomas.{args.package} ({args.ref} = {commit[:10]}, seed {args.seed})\n")
    print(f"{killed} of {len(valid)} mutants killed: **{score}** (drawn at random from {total}; "
          f"{sum(r.outcome == 'timeout' for r in valid)} by timeout; "
          f"{time.perf_counter() - started:.0f} s)\n")
    print("| module | sites | run | killed |\n|---|---|---|---|")
    for module, row in report["per_module"].items():
        print(f"| {module} | {row['sites']} | {row['run']} | {row['killed']} |")
    print("\n### Survivors\n")
    for r in sorted((r for r in valid if r.outcome == "survived"), key=lambda r: (r.module, r.line)):
        print(f"- `{r.module}:{r.line}`: `{r.description}`")


if __name__ == "__main__":
    main()
