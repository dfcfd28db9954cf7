"""The check kinds: one declaration per kind of check a rule can run (its name, its parameters
with their dimensions, its function). A rule file's ``check:`` names a kind; the rule's
``params`` are validated against the kind's parameters (``splatscan.checks.rules``) and the
engine calls the kind's function (``splatscan.checks.engine.evaluate_rules``).

A kind is declared where its function is written::

    @check_kind("obstruction", clear_depth="length", clear_height="length", tolerance="length")
    def obstruction(rule: Rule, site: Site) -> RuleResult: ...

Dimensions: those of ``splatscan.checks.rules.SI_UNITS`` (a quantity with its unit), or
``classes`` (a list of class names) or ``ids`` (a list of asset ids). The built-in kinds live
in the modules of ``BUILTIN_MODULES``; ``kinds()`` imports them before it answers."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from splatscan.checks.engine import RuleResult, Site
    from splatscan.checks.rules import Rule

CheckFunction = Callable[["Rule", "Site"], "RuleResult"]

BUILTIN_MODULES = ("splatscan.checks.engine",)  # the modules whose functions are the built-in kinds
LIST_DIMENSIONS = ("classes", "ids")
QUANTITY_DIMENSIONS = ("length", "area", "mass", "ratio")  # splatscan.checks.rules.SI_UNITS


@dataclass(frozen=True)
class CheckKind:
    name: str
    params: Mapping[str, str]  # parameter -> dimension
    function: CheckFunction
    module: str


_KINDS: dict[str, CheckKind] = {}


def check_kind(name: str, **params: str) -> Callable[[CheckFunction], CheckFunction]:
    """Declare ``name`` a check kind with ``params`` (parameter=dimension), run by the
    decorated function. A second declaration of a name from another function is refused."""
    bad = {k: d for k, d in params.items() if d not in QUANTITY_DIMENSIONS + LIST_DIMENSIONS}
    if bad:
        k, d = next(iter(bad.items()))
        raise ValueError(f"check kind {name!r}: parameter {k!r} has unknown dimension {d!r} "
                         f"(one of {', '.join(QUANTITY_DIMENSIONS + LIST_DIMENSIONS)})")

    def register(function: CheckFunction) -> CheckFunction:
        old = _KINDS.get(name)
        kind = CheckKind(name, dict(params), function, function.__module__)
        if old is not None and (old.module, old.function.__qualname__) != (kind.module, function.__qualname__):
            raise ValueError(f"check kind {name!r} is declared twice: {old.module}.{old.function.__qualname__} "
                             f"and {kind.module}.{function.__qualname__}")
        _KINDS[name] = kind
        return function

    return register


def unregister(name: str) -> None:
    """Forget the kind ``name`` (a kind declared for a while, e.g. by a test)."""
    _KINDS.pop(name, None)


def kinds() -> dict[str, CheckKind]:
    """Every declared kind, the built-in ones included: {name: CheckKind}."""
    for module in BUILTIN_MODULES:
        importlib.import_module(module)
    return dict(_KINDS)
