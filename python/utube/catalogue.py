"""The preset catalogue: named scenes, registered by the packages that define them.

``names()`` lists every preset, ``get(name)`` builds one, ``describe(name)`` says in a
line what it is. The catalogue itself holds no scene: a package registers its presets
(``register``) from a function that Python's entry points name, in the group
``utube.presets`` (pyproject.toml). utube's own are the paper's and its neighbours'
(``utube.paper.presets``); another package adds its containers the same way, without
editing this one:

    [project.entry-points."utube.presets"]
    mylab = "mylab.presets:register"        # register(catalogue) calls catalogue.register

The providers load on the first lookup. A width rule (``register_width_rule``) gives a
swept arm width d_t its outer width L_x (a sweep file's ``outer_width``).

Layer: the engine facade (docs/architecture.md); it imports only ``utube.scene``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from .scene import Scene

__all__ = [
    "ENTRY_POINT_GROUP",
    "register",
    "register_width_rule",
    "names",
    "get",
    "describe",
    "width_rule",
    "width_rules",
]

ENTRY_POINT_GROUP = "utube.presets"

_PRESETS: dict[str, tuple[Callable[[], Scene], str]] = {}
_WIDTH_RULES: dict[str, Callable[[float], float]] = {}
_loaded = False


def register(name: str, factory: Callable[[], Scene], description: str) -> None:
    """Add the preset ``name``: ``factory()`` builds its Scene, ``description`` is one line."""
    if not name or not isinstance(name, str):
        raise ValueError(f"a preset's name must be a non-empty string, got {name!r}")
    _PRESETS[name] = (factory, description)


def register_width_rule(name: str, rule: Callable[[float], float]) -> None:
    """Add the rule ``name``: ``rule(d_t)`` is the outer width L_x for an arm width d_t."""
    _WIDTH_RULES[name] = rule


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        ep.load()(sys.modules[__name__])


def names() -> tuple[str, ...]:
    """Every preset, in the order of registration."""
    _load()
    return tuple(_PRESETS)


def get(name: str) -> Scene:
    """The preset ``name`` (``names()`` lists them)."""
    _load()
    if name not in _PRESETS:
        raise ValueError(f"unknown preset {name!r}; the presets are " + ", ".join(_PRESETS))
    return _PRESETS[name][0]()


def describe(name: str) -> str:
    """One line on what the preset ``name`` is."""
    get(name)
    return _PRESETS[name][1]


def width_rule(name: str) -> Callable[[float], float]:
    """The width rule ``name`` (``width_rules()`` lists them)."""
    _load()
    if name not in _WIDTH_RULES:
        raise ValueError(
            f"unknown width rule {name!r}; the rules are " + ", ".join(_WIDTH_RULES or ["none"])
        )
    return _WIDTH_RULES[name]


def width_rules() -> tuple[str, ...]:
    """Every registered width rule."""
    _load()
    return tuple(_WIDTH_RULES)
