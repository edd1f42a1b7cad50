"""The one Registry: a mapping by name, register (also as a decorator), one unknown-name error."""

from __future__ import annotations

import pytest

from thomas.errors import InputError
from thomas.registry import Registry


def test_a_registry_reads_as_a_mapping_in_registration_order():
    shapes = Registry("shape", {"square": 4, "hexagon": 6})
    shapes.register("triangle", 3)
    assert list(shapes) == ["square", "hexagon", "triangle"]
    assert dict(shapes.items()) == {"square": 4, "hexagon": 6, "triangle": 3}
    assert "hexagon" in shapes and "circle" not in shapes and len(shapes) == 3
    assert shapes.names() == ("hexagon", "square", "triangle")
    assert shapes.get("square") == shapes["square"] == 4


def test_register_as_a_decorator_returns_what_it_decorates():
    makers = Registry("maker")

    @makers.register("one")
    def one():
        return 1

    assert makers.get("one") is one and one() == 1


def test_an_unknown_name_is_one_input_error_naming_the_option_and_the_valid_names():
    shapes = Registry("shape", {"square": 4, "hexagon": 6})
    with pytest.raises(InputError) as caught:
        shapes.get("circle", option="--shape")
    assert str(caught.value) == "--shape: unknown shape 'circle'; valid: hexagon, square"
    with pytest.raises(InputError, match="unknown shape"):
        shapes.get(["unhashable"])
    with pytest.raises(KeyError):
        shapes["circle"]  # plain mapping access keeps the mapping contract


def test_a_name_is_registered_once_unless_replaced():
    shapes = Registry("shape", {"square": 4})
    with pytest.raises(ValueError, match="already registered"):
        shapes.register("square", 5)
    shapes.register("square", 5, replace=True)
    assert shapes["square"] == 5
    with pytest.raises(ValueError, match="non-empty string"):
        shapes.register("", 1)
