"""The sweep specification: an experiment, its configurations and seeds, and the runs they make."""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from collections.abc import Iterable
from os import PathLike
from pathlib import Path

import numpy as np

from thomas.errors import InputError
from thomas.analysis.study import RESULTS_FILE
from thomas.experiments.records import config_id
from thomas.params import Seed, check

SPEC_FILE = "sweep.json"
"""The spec of the sweep in its folder (a resumed sweep must match it)."""
RUNS_FOLDER = "runs"
"""The folder of the run records, ``runs/<config_id>/seed-<seed>.parquet``."""
SUMMARY_FILE = "summary.json"
"""Counts and failures of the last call."""
MAX_RUNS = 1_000_000
"""Most runs (configs x seeds) one sweep may hold; each is a file in ``runs/``."""


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: the ``index``-th config (``config_id``) with ``seed``."""

    config_index: int
    config: dict
    seed: int

    @property
    def config_id(self) -> str:
        return config_id(self.config)

    def record_path(self, out: Path) -> Path:
        return out / RUNS_FOLDER / self.config_id / f"seed-{self.seed}.parquet"

    def error_path(self, out: Path) -> Path:
        return out / RUNS_FOLDER / self.config_id / f"seed-{self.seed}.error.json"


@dataclass
class SweepSpec:
    """An experiment, its configurations and seeds.

    Parameters
    ----------
    experiment : str
        Registered name or ``"package.module:function"``.
    configs : list of dict
        JSON-serialisable configurations (distinct).
    seeds : list of int
    """

    experiment: str
    configs: list[dict] = field(default_factory=lambda: [{}])
    seeds: list[int] = field(default_factory=lambda: [0])

    def __post_init__(self):
        if not isinstance(self.experiment, str) or not self.experiment:
            raise InputError(f"must be an experiment name, got {self.experiment!r}",
                             option="experiment")
        if isinstance(self.configs, (str, dict)) or not isinstance(self.configs, Iterable):
            raise InputError(f"must be a list of objects, got {self.configs!r}", option="configs")
        if isinstance(self.seeds, (str, dict)) or not isinstance(self.seeds, Iterable):
            raise InputError(f"must be a list of integers, got {self.seeds!r}", option="seeds")
        self.configs, self.seeds = list(self.configs), list(self.seeds)
        for i, c in enumerate(self.configs):
            if not isinstance(c, dict):
                raise InputError(f"config {i} must be an object, got {c!r}", option="configs")
        self.seeds = [check("seeds", s, Seed()) for s in self.seeds]
        self.configs = [dict(c) for c in self.configs]
        if not self.configs or not self.seeds:
            raise InputError("a sweep needs at least one config and one seed")
        try:
            ids = [config_id(c) for c in self.configs]
        except (TypeError, ValueError) as error:
            raise InputError(f"configs must be JSON (finite numbers, strings, lists, objects): "
                             f"{error}", option="configs") from None
        if len(set(ids)) != len(ids):
            raise InputError("configs must be distinct", option="configs")
        if len(set(self.seeds)) != len(self.seeds):
            raise InputError("seeds must be distinct", option="seeds")
        if len(self.configs) * len(self.seeds) > MAX_RUNS:
            raise InputError(f"{len(self.configs)} configs x {len(self.seeds)} seeds is more than "
                             f"{MAX_RUNS} runs", option="seeds")

    @classmethod
    def grid(cls, experiment: str, *, base: dict | None = None, grid: dict | None = None,
             seeds: Iterable[int] = (0,)) -> SweepSpec:
        """Cartesian product of ``grid`` values (key -> list) over ``base``."""
        base = dict(base or {})
        grid = dict(grid or {})
        keys = list(grid)
        size = int(np.prod([len(grid[k]) for k in keys], dtype=np.float64)) if keys else 1
        if size > MAX_RUNS:
            raise InputError(f"the grid has {size:.3g} configurations; at most {MAX_RUNS}",
                             option="grid")
        configs = [{**base, **dict(zip(keys, values))}
                   for values in itertools.product(*(grid[k] for k in keys))]
        return cls(experiment, configs, list(seeds))

    def tasks(self) -> list[RunTask]:
        """All runs, config-major."""
        return [RunTask(i, c, s) for i, c in enumerate(self.configs) for s in self.seeds]

    def as_dict(self) -> dict:
        return {"experiment": self.experiment, "configs": self.configs, "seeds": self.seeds}

    @classmethod
    def from_dict(cls, document: dict) -> SweepSpec:
        """From ``{"experiment", "configs" | ("base", "grid"), "seeds"}``.

        Raises
        ------
        InputError
            A document that is not such an object (names the key at fault).
        """
        if not isinstance(document, dict):
            raise InputError(f"a sweep spec must be a JSON object, got {type(document).__name__}")
        unknown = sorted(set(document) - {"experiment", "configs", "base", "grid", "seeds"})
        if unknown:
            raise InputError(f"unknown key(s) {', '.join(unknown)}; expected experiment, configs | "
                             "base + grid, seeds")
        if "experiment" not in document:
            raise InputError("missing key 'experiment'")
        if "grid" in document or "base" in document:
            if "configs" in document:
                raise InputError("give either configs or base + grid, not both")
            for key in ("base", "grid"):
                if not isinstance(document.get(key) or {}, dict):
                    raise InputError(f"must be an object, got {document[key]!r}", option=key)
            for key, values in (document.get("grid") or {}).items():
                if isinstance(values, (str, dict)) or not isinstance(values, list) or not values:
                    raise InputError(f"grid values must be a non-empty list, got {values!r}",
                                     option=f"grid.{key}")
            return cls.grid(document["experiment"], base=document.get("base"),
                            grid=document.get("grid"), seeds=document.get("seeds", [0]))
        return cls(document["experiment"], document.get("configs", [{}]),
                   document.get("seeds", [0]))

    @classmethod
    def read(cls, path: str | PathLike) -> SweepSpec:
        """A spec from a JSON file (``--spec``, a sweep folder's ``sweep.json``).

        Raises
        ------
        InputError
            Not UTF-8 JSON, or not a valid spec (names the file and, for JSON, line and column).
        """
        path = Path(path)
        if path.is_dir():
            raise InputError("is a folder, expected a JSON file", path=path)
        try:
            document = json.loads(path.read_bytes().decode("utf-8"))
        except UnicodeDecodeError as error:
            raise InputError(f"not UTF-8 text ({error.reason} at byte {error.start})",
                             path=path) from None
        except json.JSONDecodeError as error:
            raise InputError(f"not JSON: {error.msg} (column {error.colno})", path=path,
                             line=error.lineno) from None
        try:
            return cls.from_dict(document)
        except InputError as error:
            raise error.located(path=path) from None
