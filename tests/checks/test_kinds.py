"""The check kinds registry: a kind declared once (name, parameters, function) is what the rule
files validate against and what the engine runs; a toy kind added from outside the package works
end to end (tests/checks/test_stage.py runs it through `splatscan check` as well)."""

from __future__ import annotations

import pytest

from splatscan.checks import kinds as K
from splatscan.checks.engine import FAIL, PASS, Item, RuleResult, Site, Subject, evaluate_rules
from splatscan.checks.rules import load_rules
from splatscan.errors import FormatError
from splatscan.register.model import OrientedBox, Storey

TOY = "toy_max_top"
TOY_RULES = """ruleset: toy
title: a toy rule set
rules:
  - id: toy-top
    check: toy_max_top
    source: {standard: toy, clause: "1"}
    applies_to: [fire alarm]
    severity: minor
    params:
      max_top: {value: 2.0, unit: m, original: 200 cm}
      exempt: [7]
"""


def toy_max_top(rule, site: Site) -> RuleResult:
    """Every subject of the rule's classes whose top is above ``max_top`` fails."""
    res = RuleResult(rule, [])
    limit = rule.value("max_top")
    for s in site.subjects:
        if s.label in rule.applies_to and s.id not in rule.value("exempt"):
            status = FAIL if s.top > limit else PASS
            res.items.append(Item(status, [s.id], [], s.storey, {"top_m": round(s.top, 3)}, f"top {s.top:.2f} m",
                                  {"max_top_m": limit}, list(s.obox.center)))
    return res


@pytest.fixture
def toy_kind():
    K.check_kind(TOY, max_top="length", exempt="ids")(toy_max_top)
    yield TOY
    K.unregister(TOY)


def alarm(i, top):
    return Subject(i, "fire alarm", "L0", None, OrientedBox((1.0, 0.05, top - 0.05), (0.1, 0.1, 0.1), 0.0))


def test_the_builtin_kinds_are_declared_once_with_their_functions():
    from splatscan.checks import engine

    known = K.kinds()
    assert set(known) >= {"travel_distance", "mounting_height", "obstruction", "exit_sign_at_door",
                          "exit_sign_visible"}
    assert known["obstruction"].function is engine.obstruction
    assert list(known["obstruction"].params) == ["clear_depth", "clear_height", "tolerance"]
    for r in load_rules().rules:  # every built-in rule's params are its kind's, no more, no less
        assert set(r.params) == set(known[r.check].params), r.id


def test_a_toy_kind_is_validated_and_run_by_the_engine(toy_kind, tmp_path):
    f = tmp_path / "toy.yaml"
    f.write_text(TOY_RULES)
    (rule,) = load_rules([f]).rules
    assert rule.check == TOY and rule.value("max_top") == 2.0 and rule.value("exempt") == [7]
    site = Site([Storey("L0", 0, 0.0, 3.0)], [], [alarm(1, 1.5), alarm(2, 2.4), alarm(7, 2.9)], {})
    (res,) = evaluate_rules([rule], site)
    assert [(i.assets, i.status) for i in res.items] == [([1], PASS), ([2], FAIL)]
    # its parameters are the declared ones: an unknown or a missing one is refused, naming the field
    f.write_text(TOY_RULES.replace("exempt: [7]", "exempt: [7]\n      extra: {value: 1, unit: m}"))
    with pytest.raises(FormatError, match="unknown parameter 'extra' of check 'toy_max_top'"):
        load_rules([f])
    f.write_text(TOY_RULES.replace("      exempt: [7]\n", ""))
    with pytest.raises(FormatError, match="missing parameter 'exempt'"):
        load_rules([f])


def test_an_undeclared_kind_is_refused_by_the_rule_file(tmp_path):
    f = tmp_path / "toy.yaml"
    f.write_text(TOY_RULES)
    with pytest.raises(FormatError, match="unknown check 'toy_max_top'") as exc:
        load_rules([f])
    assert "obstruction" in str(exc.value)  # the known kinds are listed


def test_a_kind_declared_twice_or_with_an_unknown_dimension_is_refused(toy_kind):
    def other(rule, site):
        return RuleResult(rule, [])

    with pytest.raises(ValueError, match="declared twice"):
        K.check_kind(TOY, max_top="length")(other)
    with pytest.raises(ValueError, match="unknown dimension 'furlong'"):
        K.check_kind("toy_bad", depth="furlong")
    K.check_kind(TOY, max_top="length", exempt="ids")(toy_max_top)  # the same declaration again: kept
    assert K.kinds()[TOY].function is toy_max_top


def test_the_docs_table_lists_every_builtin_kind_with_its_parameters():
    import re
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "checks.md").read_text()
    rows = dict(re.findall(r"^\| `([a-z_]+)` \| (.+) \|$", text, re.M))
    for name, kind in K.kinds().items():
        assert name in rows, name
        assert set(re.findall(r"`([a-z_]+)`", rows[name])) == set(kind.params), name
