"""The public surface: every documented short import works, every ``__all__`` name exists.

The documented imports are read from the Python code blocks of ``README.md`` and ``docs/*.md``
and from the ``::`` examples in the subpackages' docstrings, so a renamed or removed export
fails here rather than in a reader's session.
"""

import ast
import importlib
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import thomas

ROOT = Path(__file__).resolve().parents[2]
#: Optional extras: an import that needs one of these is skipped where it is not installed.
EXTRAS = ("mujoco", "gymnasium", "mcap", "mcap_ros2", "rosbags", "ray")
#: The short imports the project promises (issue 12, item 4).
PROMISED = [
    "from thomas.information import entropy, mutual_information, circular_shift_test, schedule_redraw_test, "
    "benjamini_hochberg, p_star",
    "from thomas.selfdetect import SelfDetector",
    "from thomas.vision import patch_features",
    "from thomas.learning import LWPR, VisualModel, VisuospatialMemory",
    "from thomas.analysis import PhaseDetector",
    "from thomas.exploration import make_strategy",
    "from thomas.io import atomic_path, write_csv_atomic, save_figure, markdown_table",
    "from thomas.sim import World, EyeCamera, generate_panel",
    "from thomas.envs import DoorbellPanelEnv, MotorBabblingEnv, ENV_IDS",
]
SUBPACKAGES = sorted(m.name for m in pkgutil.iter_modules(thomas.__path__, "thomas.") if m.ispkg)


def _imports_in(code: str) -> list[str]:
    """``import thomas...`` / ``from thomas... import ...`` statements of a code snippet."""
    try:
        nodes = ast.walk(ast.parse(code))
    except SyntaxError:  # not a whole program (a doctest, a fragment): take the lines that parse
        statements = []
        for line in code.splitlines():
            try:
                statements.extend(ast.walk(ast.parse(line.strip())))
            except SyntaxError:
                continue
        nodes = statements
    found = []
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "thomas":
            found.append(ast.unparse(node))
        elif isinstance(node, ast.Import) and any(a.name.split(".")[0] == "thomas" for a in node.names):
            found.append(ast.unparse(node))
    return found


def _documented_imports() -> list[str]:
    found = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for block in re.findall(r"```(?:python|py)\n(.*?)```", path.read_text(encoding="utf-8"), re.S):
            found += _imports_in(block)
    for name in ["thomas", *SUBPACKAGES]:
        spec = importlib.util.find_spec(name)
        docstring = ast.get_docstring(ast.parse(Path(spec.origin).read_text(encoding="utf-8"))) or ""
        for example in re.findall(r"::\n\n((?:    .*\n?|\n)+)", docstring):
            found += _imports_in("\n".join(line[4:] for line in example.splitlines()))
    return sorted(set(found))


def _missing_extra(error: ImportError) -> str | None:
    """The optional module behind an ImportError (itself or the error it was raised from)."""
    while error is not None:
        if isinstance(error, ImportError) and (error.name or "").split(".")[0] in EXTRAS:
            return error.name
        error = error.__cause__
    return None


def _execute(statement: str) -> None:
    try:
        exec(statement, {})  # noqa: S102 - the statement is an import read from our own docs
    except ImportError as error:
        if _missing_extra(error):
            pytest.skip(f"needs the optional {_missing_extra(error)!r}")
        raise


def test_documentation_shows_short_imports():
    documented = _documented_imports()
    assert len(documented) >= 10
    assert any(s.startswith("from thomas.vision import") for s in documented)


@pytest.mark.parametrize("statement", _documented_imports())
def test_documented_import_works(statement):
    _execute(statement)


@pytest.mark.parametrize("statement", PROMISED)
def test_promised_short_import_works(statement):
    _execute(statement)


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_every_subpackage_exports_what_its_all_names(name):
    try:
        package = importlib.import_module(name)
    except ImportError as error:
        if _missing_extra(error):
            pytest.skip(f"needs the optional {_missing_extra(error)!r}")
        raise
    exported = getattr(package, "__all__", None)
    assert exported, f"{name} has no __all__"
    assert len(set(exported)) == len(exported), f"{name}.__all__ repeats a name"
    missing = [n for n in exported if not hasattr(package, n)]
    assert not missing, f"{name}.__all__ names what it lacks: {missing}"


def test_analysis_does_not_import_experiments():
    """No import cycle: the phase analysis stands on information and io, not on experiments."""
    code = ("import sys, thomas.analysis, thomas.analysis.study; "
            "print(sorted(m for m in sys.modules if m.startswith('thomas.experiments')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
