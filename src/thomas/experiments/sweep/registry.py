"""The experiment registry: experiments by name, each with the check of its configs.

An experiment is a function ``fn(config: dict, seed: int) -> pandas.DataFrame`` that depends on
nothing but its arguments, registered with :func:`register_experiment` or given as
``"package.module:function"``.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable, Sequence

import pandas as pd

from thomas.errors import InputError
from thomas.registry import Registry

ExperimentFn = Callable[[dict, int], pd.DataFrame]

SELF_REGISTERING_MODULES = ("thomas.experiments.babbling", "thomas.buttons",
                            "thomas.experiments.studies")
"""Modules imported on a registry miss: they register their experiments when imported."""

EXPERIMENTS: Registry[ExperimentFn] = Registry("experiment")
"""Registered experiments by name (:func:`register_experiment`)."""
_CHECKS: dict[str, Callable[[dict], None]] = {}


def register_experiment(name: str, fn: ExperimentFn | None = None, *, check: Callable[[dict], None] | None = None):
    """Register ``fn`` under ``name`` (usable as a decorator: ``@register_experiment("x")``).

    The function must be importable at module level (workers find it by module and name).
    ``check(config)``, if given, is called on every config of a sweep before any run starts and
    raises ``ValueError`` (or :class:`InputError`) for a config the experiment cannot run, so a
    bad ``--grid`` / ``--set`` value is exit 2 before work, not a sweep of failed runs.

    Raises
    ------
    ValueError
        If another function is already registered under ``name``.
    """

    def decorate(function: ExperimentFn) -> ExperimentFn:
        existing = EXPERIMENTS[name] if name in EXPERIMENTS else None
        same = existing is not None and (
            (existing.__module__, existing.__qualname__)
            == (function.__module__, function.__qualname__))
        if existing is not None and not same:
            raise ValueError(f"experiment {name!r} is already registered ({existing.__module__})")
        EXPERIMENTS.register(name, function, replace=True)  # the same function imported again
        if check is not None:
            _CHECKS[name] = check
        return function

    return decorate if fn is None else decorate(fn)


def available_experiments() -> list[str]:
    """Registered experiment names (after importing the self-registering modules that import)."""
    _import_self_registering()
    return list(EXPERIMENTS.names())


def _import_self_registering() -> None:
    for module in SELF_REGISTERING_MODULES:
        try:
            importlib.import_module(module)
        except ImportError:  # an optional extra (e.g. mujoco) is missing
            continue


def check_configs(experiment: str, configs: Sequence[dict]) -> None:
    """Run the experiment's registered config check (if any) on every config.

    Raises
    ------
    InputError
        Naming the first config the experiment cannot run and its key (option
        ``--set/--grid KEY``).
    """
    check = _CHECKS.get(experiment)
    if check is None:
        return
    for config in configs:
        try:
            check(dict(config))
        except (ValueError, TypeError) as error:
            known = isinstance(error, InputError)
            message = error.message if known else str(error)
            key = f" {error.option}" if known and error.option else ""
            shown = json.dumps(config, sort_keys=True, default=repr)
            raise InputError(f"{message} (config {shown})", option=f"--set/--grid{key}") from None


def get_experiment(name: str) -> ExperimentFn:
    """The experiment registered as ``name``, or the function ``"package.module:function"``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the registered ones).
    """
    if ":" in name:
        module, _, attribute = name.partition(":")
        try:
            function = importlib.import_module(module)
            for part in attribute.split("."):
                function = getattr(function, part)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"cannot import experiment {name!r}: {error}") from None
        if not callable(function):
            raise ValueError(f"experiment {name!r} is not callable")
        return function
    if name not in EXPERIMENTS:
        _import_self_registering()
    if name not in EXPERIMENTS:
        unknown = EXPERIMENTS.unknown(name)
        raise InputError(f"{unknown.message} (or give 'package.module:function')")
    return EXPERIMENTS[name]
