"""Parameters declared once: constraints, one budget, one message shape.

A parameter's constraints are declared where the parameter lives, as a mapping from its name to a
:class:`Constraint` (scikit-learn's ``_parameter_constraints``). :func:`check` validates one value
(``check_scalar``), :func:`validate` a whole mapping of values against the declarations: unknown
keys refused, missing ones given their defaults, every value checked and converted (an integral
float such as JSON's ``1e3`` becomes an ``int``). A refusal is an :class:`thomas.errors.InputError`
in one shape, naming the parameter (or the command-line option it was given as)::

    --pushes: must be an integer >= 1, got 0

Resource bounds come from one :data:`BUDGET`, so a sweep config, a command-line option and a
library call refuse the same work. Seeds are bounded by :data:`MAX_SEED` where they are parsed:
every seed is stored as a 64-bit integer (numpy, Parquet).

Constraints (:data:`CONSTRAINTS`): :class:`Integer`, :class:`Real`, :class:`Choice`,
:class:`Seed`, :class:`Flag`, :class:`ListOf`, :class:`Optional`.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from thomas.errors import InputError

__all__ = [
    "BUDGET",
    "Budget",
    "CONSTRAINTS",
    "Choice",
    "Constraint",
    "Flag",
    "Integer",
    "LEVEL",
    "ListOf",
    "MAX_SEED",
    "Optional",
    "Real",
    "Refused",
    "Seed",
    "check",
    "refuse",
    "validate",
]

MAX_SEED = 2**63 - 1
"""Largest seed: seeds are stored as signed 64-bit integers (numpy ``int64``, Parquet ``INT64``)."""


@dataclass(frozen=True)
class Budget:
    """The most work one run may ask for; every experiment and command bounds its sizes by it.

    Attributes
    ----------
    simulated_s : float
        Longest simulated recording, seconds of robot time (one day).
    fps : float
        Fastest simulated camera, frames per second.
    frames : int
        Most frames of one simulated recording (``duration_s * fps``).
    steps : int
        Most steps of one learning curve.
    evaluations : int
        Most detector refits or evidence points of one run (each is a full test).
    pushes : int
        Most training pushes of one button run (each is a simulated reach).
    eval_pushes : int
        Most exploitation pushes per checkpoint of a button run.
    candidates : int
        Most candidate behaviours per push (each an LWPR prediction and a landing distribution).
    trials : int
        Most Bernoulli trials per step of binomial noise.
    """

    simulated_s: float = 86_400.0
    fps: float = 1000.0
    frames: int = 2_592_000
    steps: int = 1_000_000
    evaluations: int = 100_000
    pushes: int = 1_000_000
    eval_pushes: int = 10_000
    candidates: int = 100_000
    trials: int = 1_000_000


BUDGET = Budget()
"""The budget every declaration refers to (thirty days' frames at 1 Hz or a day at 30 fps)."""


class Refused(Exception):
    """Raised by :meth:`Constraint.convert` for a value outside the constraint."""


def _shown(value) -> str:
    """A value as the user typed it: numbers plainly, text quoted."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return repr(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    return repr(value)


class Constraint(ABC):
    """What values a parameter takes: :meth:`convert` checks one, :meth:`describe` says what."""

    @abstractmethod
    def convert(self, value):
        """The value in its canonical type; raise :class:`Refused` if it is not allowed."""

    @abstractmethod
    def describe(self) -> str:
        """Words that follow "must be", e.g. ``"an integer >= 1"``."""


def _bound(value) -> str:
    """A bound plainly: ``0`` and ``1000000`` for integral floats, else the shortest repr."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    return _shown(value)


def _bounds_text(low, high, closed: str, kind: str) -> str:
    fmt = _bound
    left, right = closed in ("both", "left"), closed in ("both", "right")
    if low is not None and high is not None:
        return f"{kind} in {'[' if left else '('}{fmt(low)}, {fmt(high)}{']' if right else ')'}"
    if low is not None:
        return f"{kind} {'>=' if left else '>'} {fmt(low)}"
    if high is not None:
        return f"{kind} {'<=' if right else '<'} {fmt(high)}"
    return kind


def _inside(x, low, high, closed: str) -> bool:
    left, right = closed in ("both", "left"), closed in ("both", "right")
    if low is not None and not (x >= low if left else x > low):
        return False
    return high is None or (x <= high if right else x < high)


@dataclass(frozen=True)
class Integer(Constraint):
    """An integer in ``[low, high]`` (a bound of ``None`` is open-ended). Unless ``strict``, an
    integral float is accepted and converted (JSON's ``1e3`` -> ``1000``); booleans and text never
    are."""

    low: int | None = None
    high: int | None = None
    strict: bool = False

    def convert(self, value):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise Refused
        if not isinstance(value, numbers.Integral):
            if self.strict or not math.isfinite(value) or value != math.floor(value):
                raise Refused
        number = int(value)
        if not _inside(number, self.low, self.high, "both"):
            raise Refused
        return number

    def describe(self) -> str:
        return _bounds_text(self.low, self.high, "both", "an integer")


@dataclass(frozen=True)
class Real(Constraint):
    """A finite number inside an interval; ``closed`` is ``"both"``, ``"left"``, ``"right"`` or
    ``"neither"`` (which ends belong to it)."""

    low: float | None = None
    high: float | None = None
    closed: str = "both"

    def convert(self, value):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise Refused
        number = float(value)
        if not math.isfinite(number) or not _inside(number, self.low, self.high, self.closed):
            raise Refused
        return number

    def describe(self) -> str:
        return _bounds_text(self.low, self.high, self.closed, "a finite number")


@dataclass(frozen=True)
class Choice(Constraint):
    """One of the given values (names from a registry)."""

    values: tuple

    def __init__(self, values: Iterable):
        object.__setattr__(self, "values", tuple(values))

    def convert(self, value):
        if isinstance(value, str | int | float | bool) and value in self.values:
            return value
        raise Refused

    def describe(self) -> str:
        return f"one of {', '.join(str(v) for v in self.values)}"


@dataclass(frozen=True)
class Seed(Integer):
    """A random seed: an integer (not a float) in ``[0, MAX_SEED]``."""

    low: int | None = 0
    high: int | None = MAX_SEED
    strict: bool = True

    def describe(self) -> str:
        return f"a seed (an integer in [0, {MAX_SEED}])"


@dataclass(frozen=True)
class Flag(Constraint):
    """``True`` or ``False`` (not 0 or 1)."""

    def convert(self, value):
        if not isinstance(value, bool):
            raise Refused
        return value

    def describe(self) -> str:
        return "true or false"


@dataclass(frozen=True)
class ListOf(Constraint):
    """A list of values each under ``item``, at most ``max_length`` long; returned as a tuple."""

    item: Constraint
    max_length: int | None = None
    distinct: bool = False

    def convert(self, value):
        if isinstance(value, str | bytes | Mapping) or not isinstance(value, Iterable):
            raise Refused
        items = tuple(self.item.convert(v) for v in value)
        if self.max_length is not None and len(items) > self.max_length:
            raise Refused
        if self.distinct and len(set(items)) != len(items):
            raise Refused
        return items

    def describe(self) -> str:
        most = "" if self.max_length is None else f" (at most {self.max_length})"
        each = "distinct " if self.distinct else ""
        return f"a list of {each}values{most}, each {self.item.describe()}"


@dataclass(frozen=True)
class Optional(Constraint):
    """``None`` (null) or a value under ``inner``."""

    inner: Constraint

    def convert(self, value):
        return None if value is None else self.inner.convert(value)

    def describe(self) -> str:
        return f"null or {self.inner.describe()}"


CONSTRAINTS = {cls.__name__: cls for cls in (Integer, Real, Choice, Seed, Flag, ListOf, Optional)}
"""The constraint types by name."""

LEVEL = Real(0.0, 1.0, closed="neither")
"""An error level (``alpha``): a number strictly between 0 and 1."""


def refuse(name: str, wanted: str, value) -> InputError:
    """The :class:`InputError` of the one message shape: ``name: must be wanted, got value``."""
    return InputError(f"must be {wanted}, got {_shown(value)}", option=name)


def check(name: str, value, constraint: Constraint):
    """``value`` converted under ``constraint``.

    Parameters
    ----------
    name : str
        The parameter or option named in the error (``"n_steps"``, ``"--pushes"``).
    value
        What was given.
    constraint : Constraint

    Returns
    -------
    The value in the constraint's canonical type (``int``, ``float``, ``tuple``, ...).

    Raises
    ------
    InputError
        ``name: must be <constraint>, got <value>``.
    """
    try:
        return constraint.convert(value)
    except Refused:
        raise refuse(name, constraint.describe(), value) from None


def validate(values: Mapping, constraints: Mapping[str, Constraint], defaults: Mapping = (),
             *, where: str | None = None, complete: bool = True) -> dict:
    """Every value of ``values`` checked against its declaration, defaults filled in.

    Parameters
    ----------
    values : mapping
        Parameter name -> value given (a sweep config, options).
    constraints : mapping of str to Constraint
        The declaration: every accepted name.
    defaults : mapping
        Values of the names not given; a declared name without a default must be given.
    where : str, optional
        What the values configure (``"synthetic_curve"``), named in the message of unknown keys.
    complete : bool
        Fill in (and require) every declared name; with ``False`` only the names given are
        returned.

    Returns
    -------
    dict
        Name -> converted value, in the order of ``constraints``.

    Raises
    ------
    InputError
        An unknown name (listing the valid ones), a missing one, or a value outside its
        constraint (the first in declaration order).
    """
    if not isinstance(values, Mapping):
        raise InputError(f"must be an object of named parameters, got {_shown(values)}",
                         option=where)
    defaults = dict(defaults)
    unknown = [str(key) for key in values if key not in constraints]
    if unknown:
        others = f" (also {', '.join(unknown[1:])})" if len(unknown) > 1 else ""
        of = f" of {where}" if where else ""
        raise InputError(f"unknown key{of}{others}; valid: {', '.join(constraints)}",
                         option=unknown[0])
    checked = {}
    for name, constraint in constraints.items():
        if name in values:
            checked[name] = check(name, values[name], constraint)
        elif not complete:
            continue
        elif name in defaults:
            checked[name] = defaults[name]
        else:
            raise InputError("must be given", option=name)
    return checked
