"""The floor plan's design layer in headless Chromium (see test_browser.py for the server and the
browser): a scan whose result has a design check (the hand-made room of tests/design, checked
in-process by run_design_check against its hand-written IFC, the check's folder stored beside
the result as the design_check stage publishes it) draws every element at its place by status, a
line per displaced and other-type element to its asset, the asset not in the design ringed; the
toggle, the status filter, the list's keyboard selection (the matched asset selected in the
table), a click on a mark, the CSV and BCF downloads; an untrusted check of a design replaced
since says both and draws nothing; a scan without a check has the layer off and never asks for it."""

from __future__ import annotations

import csv
import io
import json
import uuid

import pytest
from fixtures import new_key
from scenes import publish_registered
from test_browser import (  # noqa: F401
    CHROMIUM,
    DRIVER,
    UNLABELLED,
    browser,
    by,
    console_errors,
    resources,
    server,
    shot,
    wait,
)
from test_inspector_day import sign_in

from splatscan.design import keys
from splatscan.infra import layout
from splatscan.infra.storage import put_tree
from splatscan.inventory import AssetRecord
from splatscan.register import model as rm
from tests.design.conftest import ASSETS, CLASSES, ROOM, make_hand_scan
from tests.design.test_hand_design import write_design

needs_browser = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromium-driver are not installed "
                                                                     "(apt-get install -y chromium chromium-driver)")
# the hand-written design against the hand-made room (tests/design/test_hand_design.py): per status,
# the elements (and the one asset) the plan draws; the toilet is not checked (no such class) and not drawn
DRAWN = {"installed": 4, "displaced": 1, "other_type": 1, "missing": 1, "not_seen": 1, "not_in_design": 1}


def _hand_room_scan(client, app, auth, name: str) -> tuple[str, str]:
    """(scan id, codebook job id): the hand-made room's register (identity building frame) as a
    scan's current inventory."""
    sid = client.post("/v1/scans", json={"name": name, "classes": CLASSES}, headers=auth).json()["id"]
    w, d, h = ROOM
    rooms = (rm.Room("L0-R01", "L0", "Hand room", ((0.0, 0.0), (w, 0.0), (w, d), (0.0, d)), w * d, h),)
    recs, placed = [], []
    for oid, label, c, size, yaw in ASSETS:
        lo = tuple(v - s / 2 for v, s in zip(c, size, strict=True))
        hi = tuple(v + s / 2 for v, s in zip(c, size, strict=True))
        recs.append(AssetRecord(oid, label, 0.9, {label: 0.9}, 3, 50, c, lo, hi))
        placed.append(rm.RegisteredAsset(oid, label, 0.9, "L0", "L0-R01", c, c, rm.OrientedBox(c, size, yaw),
                                         uuid.uuid4().hex[:22], None))
    return sid, publish_registered(app, sid, name, rooms, recs, placed)


@pytest.fixture(scope="module")
def design(server, sessions):
    """The key and three scans of the hand-made room: ``checked`` (a trusted check of the design
    that is uploaded), ``stale`` (an untrusted check of a two-door design; the full design uploaded
    after it), ``plain`` (no design check)."""
    from fastapi.testclient import TestClient

    from splatscan.design.run import run_design_check

    base, app, settings, tmp = server
    auth = new_key(sessions, f"design-{uuid.uuid4().hex[:6]}")
    client = TestClient(app)
    scan, result = make_hand_scan(tmp / "hand" / "scan")
    write_design(tmp / "design.ifc")
    write_design(tmp / "few.ifc", few=True)
    run_design_check(scan, result, tmp / "design.ifc", out_dir=tmp / "checked")
    run_design_check(scan, result, tmp / "few.ifc", out_dir=tmp / "few")
    out = {"token": auth["Authorization"].split(" ", 1)[1], "auth": auth, "client": client,
           "doc": json.loads((tmp / "checked" / "design_check.json").read_text()),
           "few": json.loads((tmp / "few" / "design_check.json").read_text())}
    for key, folder in (("checked", "checked"), ("stale", "few"), ("plain", None)):
        sid, cb = _hand_room_scan(client, app, auth, f"Hand room ({key})")
        if folder:
            put_tree(app.state.storage, keys.check_key(layout.result_prefix(sid, cb), "")[:-1], tmp / folder)
            r = client.put(f"/v1/scans/{sid}/design?filename=design.ifc", content=(tmp / "design.ifc").read_bytes(),
                           headers=auth)
            assert r.status_code == 200, r.text
        out[key] = sid
    return out


def test_the_overview_says_whether_the_result_has_a_design_check(design):
    client, auth = design["client"], design["auth"]
    flags = {k: client.get(f"/v1/scans/{design[k]}/overview", headers=auth).json()["has_design_check"]
             for k in ("checked", "stale", "plain")}
    assert flags == {"checked": True, "stale": True, "plain": False}


def _drawn(d) -> dict[str, int]:
    return d.execute_script("""const n = {};
        document.querySelectorAll('[data-testid="floor-plan"] .design-el').forEach(g => {
          n[g.dataset.status] = (n[g.dataset.status] || 0) + 1; });
        return n;""")


def _listed(d) -> list[str]:
    return d.execute_script("return [...document.querySelectorAll('#design-list button.dev')]"
                            ".map(b => b.dataset.status)")


@needs_browser
def test_design_layer_draws_each_status_and_works_by_keyboard(browser, server, design):
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    d, base = browser, server[0]
    sign_in(d, base, design["token"], f"/scans/{design['checked']}")
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="design-svg"] .design-el'), 15, "design layer")
    assert _drawn(d) == DRAWN
    links = d.execute_script("return [...document.querySelectorAll('.design-link')].map(l => l.dataset.status)")
    assert sorted(links) == ["displaced", "other_type"]
    legend = d.find_element(*by("design-legend")).text
    for part in ("installed (4)", "displaced (1)", "other type (1)", "missing (1)", "not seen (1)", "not in design (1)",
                 "not checked (1, not drawn)"):
        assert part in legend, (part, legend)
    assert "design layer: 4 installed" in d.find_element(*by("floor-plan")).get_attribute("aria-label")
    assert not d.find_elements(*by("design-untrusted")) and not d.find_elements(*by("design-stale"))
    assert d.execute_script(UNLABELLED) == []
    shot(d, "20-design-layer")

    # the toggle: a click hides the layer, Space (keyboard) shows it again
    toggle = d.find_element(*by("design-toggle"))
    toggle.click()
    wait(d, lambda d: not _drawn(d) and toggle.get_attribute("aria-pressed") == "false", what="layer hidden")
    assert len(d.find_elements("css selector", '[data-testid="floor-plan"] .marker')) == 7  # the assets stay
    toggle.send_keys(Keys.SPACE)
    wait(d, lambda d: _drawn(d) == DRAWN and toggle.get_attribute("aria-pressed") == "true", what="layer shown")

    # the list: the deviations by default; the filter narrows it to one status, or shows everything
    assert sorted(_listed(d)) == ["displaced", "missing", "not_in_design", "not_seen", "other_type"]
    Select(d.find_element(*by("design-filter"))).select_by_value("missing")
    assert _listed(d) == ["missing"]
    assert d.find_element("id", "design-count").text == "1 listed"
    Select(d.find_element(*by("design-filter"))).select_by_value("all")
    assert len(_listed(d)) == len(design["doc"]["elements"]) + len(design["doc"]["assets"])
    Select(d.find_element(*by("design-filter"))).select_by_value("")

    # keyboard: Enter on the displaced sign selects it on the plan and its asset (4) in the table
    item = d.find_element("css selector", '#design-list button.dev[data-status="displaced"]')
    item.send_keys(Keys.ENTER)
    key = item.get_attribute("data-key")
    wait(d, lambda d: d.find_elements("css selector", f'.design-el.selected[data-key="{key}"]'), what="sign selected")
    assert d.find_element("css selector", '[data-testid="asset-row"][data-id="4"]').get_attribute(
        "aria-selected") == "true"
    assert "Open asset 4" in d.find_element(*by("design-detail")).text
    assert d.find_element("css selector", '.marker[data-id="4"]').get_attribute("class") == "marker selected"
    # Space on the alarm the chair stands for: asset 6
    other = d.find_element("css selector", '#design-list button.dev[data-status="other_type"]')
    other.send_keys(Keys.SPACE)
    wait(d, lambda d: d.find_element("css selector", '[data-testid="asset-row"][data-id="6"]').get_attribute(
        "aria-selected") == "true", what="asset 6 selected")
    assert other.get_attribute("aria-pressed") == "true" and item.get_attribute("aria-pressed") == "false"
    # a click on the missing extinguisher's mark selects it in the list (no asset to select)
    d.execute_script("document.querySelector('.design-el[data-status=\"missing\"]').firstElementChild"
                     ".dispatchEvent(new MouseEvent('click', {bubbles: true}))")  # one query and click: no stale mark
    wait(d, lambda d: d.find_element("css selector", '#design-list button.dev[data-status="missing"]')
         .get_attribute("aria-pressed") == "true", what="missing selected from the plan")
    assert "missing" in d.find_element(*by("design-detail")).text
    assert "Open asset" not in d.find_element(*by("design-detail")).text
    assert not d.find_elements("css selector", '[data-testid="asset-row"][aria-selected="true"]')
    shot(d, "21-design-selected")

    # downloads: the CSV (one row per element and per asset of the check) and the BCF
    d.find_element(*by("design-csv")).click()
    wait(d, lambda d: "Downloaded" in d.find_element("id", "design-dl-msg").text, what="CSV downloaded")
    got = wait(d, lambda d: [p for p in d.downloads.iterdir() if p.name.endswith("design-check.csv")], what="CSV file")
    rows = list(csv.DictReader(io.StringIO(got[0].read_text())))
    assert len(rows) == len(design["doc"]["elements"]) + len(design["doc"]["assets"])
    d.find_element(*by("design-bcf")).click()
    wait(d, lambda d: [p for p in d.downloads.iterdir() if p.name.endswith("design-check.bcf")], what="BCF file")
    assert console_errors(d) == []


@needs_browser
def test_untrusted_stale_check_and_no_check_say_so(browser, server, design):
    d, base = browser, server[0]
    sign_in(d, base, design["token"], f"/scans/{design['stale']}")
    note = wait(d, lambda d: d.find_elements(*by("design-untrusted")) and d.find_element(*by("design-untrusted")),
                15, "untrusted note")
    reasons = design["few"]["alignment"]["reasons"]
    assert "could not be aligned" in note.text and reasons and all(r in note.text for r in reasons), note.text
    assert "replaced after this check ran" in d.find_element(*by("design-stale")).text
    assert not _drawn(d) and d.find_element(*by("design-toggle")).get_attribute("aria-pressed") == "false"
    assert "No BCF" in d.find_element(*by("design-no-bcf")).text and not d.find_elements(*by("design-bcf"))
    assert "not checked (2, not drawn)" in d.find_element(*by("design-legend")).text
    d.find_element(*by("design-toggle")).click()  # on: still nothing drawn where nothing was compared
    assert not _drawn(d)
    assert d.execute_script(UNLABELLED) == []
    shot(d, "22-design-untrusted")
    assert console_errors(d) == []

    sign_in(d, base, design["token"], f"/scans/{design['plain']}")
    wait(d, lambda d: d.find_elements(*by("design-none")), 15, "no design check")
    assert not d.find_element(*by("design-toggle")).is_enabled()
    assert not _drawn(d)
    assert not [n for n in resources(d) if n.startswith("/v1/") and "design" in n], resources(d)
    assert console_errors(d) == []
