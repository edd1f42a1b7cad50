"""Registries: named implementations of one concept, picked by a string.

A :class:`Registry` maps names to implementations (corrections, independence tests, exploration
strategies, sweep experiments) the way ruptures' cost factory maps ``"l2"`` to a cost class. It
reads as a mapping (``name in registry``, ``registry[name]``, iteration in registration order),
adds entries with :meth:`Registry.register` (also a decorator), lists them with
:meth:`Registry.names` and looks one up with :meth:`Registry.get`, whose refusal of an unknown
name is the same everywhere::

    --correction: unknown correction 'fdr'; valid: bh, bonferroni, by, holm
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Generic, TypeVar

from thomas.errors import InputError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Mapping, Generic[T]):
    """Named implementations of one concept.

    Parameters
    ----------
    kind : str
        What the entries are, singular (``"correction"``), named in the unknown-name error.
    entries : mapping of str to T, optional
        The first entries, in order.

    Examples
    --------
    >>> shapes = Registry("shape", {"square": 4})
    >>> @shapes.register("triangle")
    ... def triangle():
    ...     return 3
    >>> shapes.names()
    ('square', 'triangle')
    >>> shapes.get("circle")
    Traceback (most recent call last):
    ...
    thomas.errors.InputError: unknown shape 'circle'; valid: square, triangle
    """

    def __init__(self, kind: str, entries: Mapping[str, T] | None = None) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}
        for name, value in (entries or {}).items():
            self.register(name, value)

    def register(self, name: str, value: T | None = None, *, replace: bool = False):
        """Add ``value`` under ``name``; without ``value``, a decorator that adds what it decorates.

        Raises
        ------
        ValueError
            ``name`` is taken and ``replace`` is false (two implementations under one name is a
            programming error, not bad input).
        """
        if value is None:
            def decorator(item: T) -> T:
                self.register(name, item, replace=replace)
                return item

            return decorator
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.kind} name must be a non-empty string, got {name!r}")
        if name in self._entries and not replace:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._entries[name] = value
        return value

    def names(self) -> tuple[str, ...]:
        """The registered names, sorted."""
        return tuple(sorted(self._entries))

    def get(self, name: str, *, option: str | None = None) -> T:  # type: ignore[override]
        """The entry registered under ``name``.

        Parameters
        ----------
        name : str
        option : str, optional
            The command-line option or parameter the name was given as, named in the error.

        Raises
        ------
        InputError
            ``unknown <kind> <name>; valid: <names>``.
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):  # TypeError: an unhashable name
            raise self.unknown(name, option=option) from None

    def unknown(self, name, *, option: str | None = None) -> InputError:
        """The error for a name that is not registered (for callers that check first)."""
        return InputError(f"unknown {self.kind} {name!r}; valid: {', '.join(self.names())}",
                          option=option)

    def __getitem__(self, name: str) -> T:
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, names={list(self._entries)})"

