"""Inspectors' corrections in the web inventory, in headless Chromium (see test_browser.py for
the server and the browser), on the fabricated scan of tests/services (a door, a window and a fire
extinguisher seen in four 96 x 72 views): on an asset's page relabel it and Undo, set its
attributes from the keyboard, a change made elsewhere meanwhile (412: the page reloads and says
so), delete and restore it, move and resize its 3D box and Undo that, draw a box on a view to
split it and to add an asset; on the scan's page pick assets (Ctrl-click on the plan, the
selected one, typed ids), merge them (the merged-away asset's page leads to the kept one), the
edit log and Undo there; after a re-run that lost an asset, its edit listed as a conflict. The
overview (the plan and table) leaves deleted and merged-away assets out."""

from __future__ import annotations

import uuid

import numpy as np
import pytest
from fixtures import import_with_inventory, new_key, publish_codebook_result
from test_browser import (  # noqa: F401
    CHROMIUM,
    DRIVER,
    UNLABELLED,
    browser,
    by,
    console_errors,
    server,
    shot,
    wait,
)
from test_inspector_day import sign_in

needs_browser = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromium-driver are not installed "
                                                                     "(apt-get install -y chromium chromium-driver)")


@pytest.fixture(scope="module")
def edits_api(server):
    """The corrections' routes (services/api/routes/edits.py) on the server, else the browser tests skip."""
    paths = set(server[1].openapi()["paths"])
    if not {"/v1/scans/{scan_id}/edits", "/v1/scans/{scan_id}/assets/merge"} <= paths:
        pytest.skip("this server has no corrections API (PATCH …/assets/{id}, POST …/assets/merge, GET …/edits)")


def _pixel_box(scan_root, view: str, rows, keep=None) -> list[int]:
    """[x, y, w, h] around the projections into ``view`` of the Gaussians ``rows`` (those ``keep``
    selects of them): the box an inspector draws over them."""
    from splatscan.scene import ScanDir

    sd = ScanDir(scan_root)
    uv, _ = sd.cameras[view].project(np.asarray(sd.gaussians().means)[rows])
    if keep is not None:
        uv = uv[keep(uv)]
    x0, y0 = np.floor(uv.min(0)).astype(int)
    x1, y1 = np.ceil(uv.max(0)).astype(int)
    return [int(x0), int(y0), int(x1 - x0), int(y1 - y0)]


@pytest.fixture(scope="module")
def corr(server, sessions):
    """The key, a client, and two fabricated scans with an inventory: ``sid`` (the browser edits
    it) and ``other`` (recorded edits for the overview's test)."""
    from fastapi.testclient import TestClient

    base, app, settings, tmp = server
    auth = new_key(sessions, f"corr-{uuid.uuid4().hex[:6]}")
    client = TestClient(app)
    sid, cb = import_with_inventory(client, app, auth, tmp / "corr")
    other, other_cb = import_with_inventory(client, app, auth, tmp / "corr-other")
    root = tmp / "corr" / "scan"
    door = np.arange(0, 40)  # fabricate.make_scan: 40 Gaussians per object, in OBJECTS' order
    left = _pixel_box(root, "v00", door, keep=lambda uv: uv[:, 0] < np.median(uv[:, 0]))
    # the background's Gaussians above the door and the window: in no asset (the codebook missed them)
    missed = _pixel_box(root, "v00", np.arange(120, 180), keep=lambda uv: uv[:, 1] < 20)
    return {"token": auth["Authorization"].split(" ", 1)[1], "auth": auth, "client": client, "app": app,
            "sid": sid, "cb": cb, "other": other, "other_cb": other_cb, "tmp": tmp, "split_box": left,
            "add_box": missed}


def test_the_overview_leaves_deleted_and_merged_assets_out(corr):
    from sqlalchemy import update

    from splatscan.infra.db import Asset

    app, client, auth, sid, cb = corr["app"], corr["client"], corr["auth"], corr["other"], corr["other_cb"]
    with app.state.sessions.begin() as s:  # the corrected rows as an edit leaves them
        s.execute(update(Asset).where(Asset.scan_id == sid, Asset.job_id == cb, Asset.object_id == 1)
                  .values(edited=True, label="window"))
        s.execute(update(Asset).where(Asset.scan_id == sid, Asset.job_id == cb, Asset.object_id == 2)
                  .values(edited=True, deleted=True))
        s.execute(update(Asset).where(Asset.scan_id == sid, Asset.job_id == cb, Asset.object_id == 3)
                  .values(edited=True, merged_into=1))
    ov = client.get(f"/v1/scans/{sid}/overview", headers=auth).json()
    assert [(a["id"], a["label"], a["edited"]) for a in ov["assets"]] == [(1, "window", True)]
    assert ov["deleted"] == 1 and ov["by_label"] == {"window": 1}


def _edit_msg(d) -> str:
    return d.find_element("css selector", '[data-testid="asset-edit"] [data-testid="edit-msg"]').text


def _wait_msg(d, part: str, what: str):
    return wait(d, lambda d: d.find_elements("css selector", '[data-testid="asset-edit"] [data-testid="edit-msg"]')
                and part in _edit_msg(d), 15, what)


def _history(d) -> list[str]:
    return d.execute_script("return [...document.querySelectorAll('[data-testid=\"asset-history\"] li')]"
                            ".map(li => li.dataset.kind + (li.dataset.reverted ? ' undone' : ''))")


@needs_browser
def test_asset_page_relabel_undo_attributes_stale_delete_restore(browser, server, edits_api, corr):
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    d, base, sid = browser, server[0], corr["sid"]
    sign_in(d, base, corr["token"], f"/scans/{sid}/assets/1")
    wait(d, lambda d: d.find_element(*by("asset-edit")).is_displayed(), 15, "corrections section")
    wait(d, lambda d: "No edits yet" in d.find_element(*by("asset-history")).text, what="empty history")
    assert "Nothing to undo" in d.find_element(*by("undo-what")).text
    assert d.execute_script(UNLABELLED) == []

    # relabel door -> window, then Undo
    Select(d.find_element(*by("relabel-select"))).select_by_visible_text("window")
    d.find_element(*by("relabel")).click()
    _wait_msg(d, "relabelled door → window", "relabelled")
    heading = d.find_element("id", "asset-h").text
    assert "Asset 1: window" in heading and "edited" in heading
    wait(d, lambda d: _history(d) == ["relabel"], what="history: the relabel")
    undo = wait(d, lambda d: d.find_elements(*by("undo")) and d.find_element(*by("undo")), what="Undo button")
    assert "relabelled door → window" in d.find_element(*by("undo-what")).text
    undo.click()
    _wait_msg(d, "Undone", "undone")
    assert "Asset 1: door" in d.find_element("id", "asset-h").text
    wait(d, lambda d: _history(d) == ["revert", "relabel undone"], what="history: the undo")

    # attributes from the keyboard: tag typed, condition chosen, Enter submits
    tag = d.find_element("id", "attr-tag")
    tag.send_keys("D-1")
    Select(d.find_element("id", "attr-condition")).select_by_visible_text("fair")
    tag.send_keys(Keys.ENTER)
    _wait_msg(d, "attributes saved (tag, condition)", "attributes saved")
    assert "tag: D-1" in d.find_element(*by("asset-attributes")).text
    assert "condition: fair" in d.find_element(*by("asset-attributes")).text

    # someone else changes the asset meanwhile: the page's delete is refused (412), reloads and says so
    r = corr["client"].patch(f"/v1/scans/{sid}/assets/1", json={"attributes": {"note": "seen from the stairs"}},
                             headers=corr["auth"])
    assert r.status_code == 200, r.text
    d.find_element(*by("delete-asset")).click()
    _wait_msg(d, "changed (by someone else, or in another tab) after this page read it", "stale edit reloaded")
    assert "note: seen from the stairs" in d.find_element(*by("asset-attributes")).text
    assert not d.find_elements(*by("asset-deleted"))
    assert d.find_element("id", "attr-note").get_attribute("value") == "seen from the stairs"
    assert any("412" in m for m in console_errors(d))  # the refused PATCH, the answer expected

    # delete, then restore with the keyboard
    d.find_element(*by("delete-asset")).click()
    _wait_msg(d, "Asset 1 deleted", "deleted")
    assert d.find_element(*by("asset-deleted")).is_displayed() and "(deleted)" in d.find_element("id", "asset-h").text
    assert not d.find_elements(*by("draw-box"))  # a deleted asset is not split
    d.find_element(*by("restore-asset")).send_keys(Keys.ENTER)
    _wait_msg(d, "Asset 1 restored", "restored")
    assert not d.find_elements(*by("asset-deleted"))
    wait(d, lambda d: _history(d) == ["restore", "delete", "attributes", "attributes", "revert", "relabel undone"],
         what="history: six edits, newest first")
    shot(d, "30-asset-corrections")
    assert console_errors(d) == []


@needs_browser
def test_asset_page_moves_and_resizes_the_3d_box_then_undoes_it(browser, server, edits_api, corr):
    from selenium.webdriver.common.keys import Keys

    d, base, sid = browser, server[0], corr["sid"]
    before = corr["client"].get(f"/v1/scans/{sid}/assets/1", headers=corr["auth"]).json()
    sign_in(d, base, corr["token"], f"/scans/{sid}/assets/1")
    wait(d, lambda d: d.find_elements(*by("box-form")) and d.find_element(*by("box-form")).is_displayed(), 15,
         "the 3D box form")
    shown = [float(d.find_element("id", f"box-max-{ax}").get_attribute("value")) for ax in "xyz"]
    assert np.allclose(shown, before["box"]["max"], atol=1e-3)

    # an impossible box (min above max) is refused in the page, nothing is sent
    top = d.find_element("id", "box-min-z")
    top.clear()
    top.send_keys(str(before["box"]["max"][2] + 1.0))
    d.find_element(*by("save-box")).click()
    _wait_msg(d, "must be numbers no larger than its max", "refused box")
    assert corr["client"].get(f"/v1/scans/{sid}/edits?asset=1&kind=box", headers=corr["auth"]).json()["items"] == []

    # raise the top by 0.25 m from the keyboard (Enter submits)
    top.clear()
    top.send_keys(str(before["box"]["min"][2]))
    z = d.find_element("id", "box-max-z")
    z.clear()
    z.send_keys(f"{before['box']['max'][2] + 0.25:.3f}", Keys.ENTER)
    _wait_msg(d, "Asset 1's box saved", "box saved")
    after = corr["client"].get(f"/v1/scans/{sid}/assets/1", headers=corr["auth"]).json()
    assert after["box"]["max"][2] == pytest.approx(before["box"]["max"][2] + 0.25, abs=2e-3)
    assert after["box"]["min"] == pytest.approx(before["box"]["min"], abs=2e-3) and after["edited"]
    wait(d, lambda d: _history(d)[:1] == ["box"], what="history: the box edit")

    # Undo puts the codebook's box back
    d.find_element(*by("undo")).click()
    _wait_msg(d, "Undone", "box undone")
    back = corr["client"].get(f"/v1/scans/{sid}/assets/1", headers=corr["auth"]).json()
    assert back["box"]["max"] == pytest.approx(before["box"]["max"], abs=1e-6)
    assert console_errors(d) == []


@needs_browser
def test_a_box_on_a_view_splits_the_asset_or_adds_one(browser, server, edits_api, corr):
    from selenium.webdriver.common.action_chains import ActionChains

    d, base, sid = browser, server[0], corr["sid"]
    sign_in(d, base, corr["token"], f"/scans/{sid}/assets/1")
    button = wait(d, lambda d: d.find_elements("css selector", '[data-testid="draw-box"][data-view="v00"]')
                  and d.find_element("css selector", '[data-testid="draw-box"][data-view="v00"]'), 15, "draw button")
    button.click()
    dialog = wait(d, lambda d: d.find_element(*by("box-dialog")).is_displayed() and d.find_element(*by("box-dialog")),
                  what="box dialog")
    canvas = dialog.find_element("id", "bt-canvas")
    wait(d, lambda d: canvas.get_attribute("data-ready") == "1", what="the view drawn")
    assert not dialog.find_element(*by("split-asset")).is_enabled()
    # a drag draws a box (in the view's pixels, whatever the canvas's size on screen)
    w = canvas.size["width"]
    ActionChains(d).move_to_element_with_offset(canvas, -w // 4, -10).click_and_hold() \
        .move_by_offset(w // 8, 20).release().perform()
    drawn = [int(dialog.find_element(*by(f"box-{k}")).get_attribute("value")) for k in "xywh"]
    assert drawn[2] > 0 and drawn[3] > 0 and drawn[0] < 48, drawn
    assert d.execute_script(UNLABELLED) == []
    # typed: the left half of the door's Gaussians on v00
    for k, v in zip("xywh", corr["split_box"], strict=True):
        field = dialog.find_element(*by(f"box-{k}"))
        field.clear()
        field.send_keys(str(v))
    assert canvas.get_attribute("data-box") == str(corr["split_box"]).replace(" ", "")
    shot(d, "31-box-dialog")
    dialog.find_element(*by("split-asset")).click()
    _wait_msg(d, "Asset 1 split: the part in the box is asset", "split")
    new_id = int(d.execute_script("return document.querySelector('[data-testid=\"asset-edit\"] .corr-msg a')"
                                  ".getAttribute('href')").rsplit("/", 1)[1])
    assert new_id > 3
    wait(d, lambda d: _history(d)[:1] == ["split"], what="history: the split")
    listed = corr["client"].get(f"/v1/scans/{sid}/assets", headers=corr["auth"]).json()["items"]
    assert {a["id"] for a in listed} >= {1, new_id}

    # a new asset from a box over Gaussians of no asset, its class chosen
    d.find_element("css selector", '[data-testid="draw-box"][data-view="v00"]').click()
    dialog = wait(d, lambda d: d.find_element(*by("box-dialog")).is_displayed() and d.find_element(*by("box-dialog")),
                  what="box dialog again")
    wait(d, lambda d: dialog.find_element("id", "bt-canvas").get_attribute("data-ready") == "1", what="view again")
    for k, v in zip("xywh", corr["add_box"], strict=True):
        dialog.find_element(*by(f"box-{k}")).send_keys(str(v))
    from selenium.webdriver.support.ui import Select

    Select(dialog.find_element(*by("add-class"))).select_by_visible_text("fire extinguisher")
    dialog.find_element(*by("add-asset")).click()
    _wait_msg(d, "added from the box on view v00", "asset added")
    assert "fire extinguisher" in d.find_element("id", "asset-h").text
    assert d.find_element(*by("asset-origin")).is_displayed()
    assert console_errors(d) == []


def _rows(d) -> list[int]:
    return d.execute_script("return [...document.querySelectorAll('[data-testid=\"asset-row\"]')]"
                            ".map(r => +r.dataset.id)")


@needs_browser
def test_scan_page_merge_log_undo_and_conflicts_after_a_rerun(browser, server, edits_api, corr):
    from selenium.webdriver.common.keys import Keys

    d, base, sid = browser, server[0], corr["sid"]
    sign_in(d, base, corr["token"], f"/scans/{sid}")
    wait(d, lambda d: d.find_element(*by("merge-card")).is_displayed(), 15, "merge card")
    before = _rows(d)
    assert 2 in before and 3 in before
    # pick: Ctrl-click on the plan (asset 2), the selected row (asset 3, by the keyboard), typed ids
    # (one query and click: the plan is drawn again when the camera path arrives)
    d.execute_script("document.querySelector('[data-testid=\"floor-plan\"] .marker[data-id=\"2\"]')"
                     ".dispatchEvent(new MouseEvent('click', {bubbles: true, ctrlKey: true}))")
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="merge-picked"] li[data-id="2"]'), what="2 picked")
    assert d.find_elements("css selector", '.pick-ring[data-id="2"]')
    assert d.find_element("css selector", '[data-testid="asset-row"][data-id="2"]').get_attribute(
        "aria-selected") == "false"  # a pick is not a selection
    d.execute_script("document.querySelector('[data-testid=\"asset-row\"][data-id=\"3\"]').focus()")  # selects it
    d.find_element(*by("merge-add-selected")).send_keys(Keys.ENTER)
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="merge-picked"] li[data-id="3"]'), what="3 picked")
    row = d.find_element("css selector", '[data-testid="asset-row"][data-id="1"]')
    row.send_keys(Keys.SPACE)  # Space on a row picks it, again takes it out
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="merge-picked"] li[data-id="1"]'), what="1 picked")
    assert "picked" in row.get_attribute("class")
    d.find_element("css selector", '[data-testid="asset-row"][data-id="1"]').send_keys(Keys.SPACE)
    wait(d, lambda d: not d.find_elements("css selector", '[data-testid="merge-picked"] li[data-id="1"]'),
         what="1 no longer picked")
    ids = d.find_element(*by("merge-ids"))
    ids.send_keys("99")
    d.find_element(*by("merge-add-ids")).click()
    assert "No asset 99" in d.find_element(*by("merge-card")).text
    merge = d.find_element(*by("merge"))
    assert merge.text == "Merge 2 assets into asset 2"
    assert d.execute_script(UNLABELLED) == []
    shot(d, "32-merge-picked")
    merge.click()
    wait(d, lambda d: "merged into asset 2" in d.find_element(*by("scan-edits")).text, 15, "merged")
    wait(d, lambda d: 3 not in _rows(d), what="asset 3 gone from the table")
    assert not d.find_elements("css selector", '[data-testid="floor-plan"] .marker[data-id="3"]')
    log_kinds = "return [...document.querySelectorAll('[data-testid=\"edit-log\"] li')].map(li => li.dataset.kind)"
    wait(d, lambda d: "merge" in d.execute_script(log_kinds), what="the merge in the log")
    # the merged-away asset's page leads to the kept one
    d.get(f"{base}/#/scans/{sid}/assets/3")
    link = wait(d, lambda d: d.find_elements(*by("merged-into")) and d.find_element(*by("merged-into")), 15,
                "merged-into link")
    assert link.text == "Open asset 2"
    d.get_log("browser")  # the 410 is the answer expected
    # Undo on the scan page takes the merge back
    d.get(f"{base}/#/scans/{sid}")
    undo = wait(d, lambda d: d.find_elements(*by("undo")) and d.find_element(*by("undo")), 15, "Undo")
    assert "merged into asset 2" in d.find_element(*by("undo-what")).text
    undo.click()
    wait(d, lambda d: "Undone" in d.find_element(*by("scan-edits")).text, 15, "merge undone")
    wait(d, lambda d: 3 in _rows(d), what="asset 3 back")
    assert console_errors(d) == []

    # a re-run that lost the extinguisher: its edit is a conflict, listed on the scan page
    r = corr["client"].patch(f"/v1/scans/{sid}/assets/3", json={"attributes": {"tag": "FE-12"}}, headers=corr["auth"])
    assert r.status_code == 200, r.text
    _rerun_without(corr, 3)
    d.refresh()
    box = wait(d, lambda d: d.find_elements(*by("edit-conflicts")) and d.find_element(*by("edit-conflicts")), 15,
               "conflicts")
    items = box.find_elements("css selector", "li[data-reason]")
    assert [(i.get_attribute("data-reason"), "FE-12" in i.text) for i in items if "FE-12" in i.text] \
        == [("not_found", True)], box.text
    assert "did not apply to this inventory" in box.text
    banner = d.find_element(*by("conflict-banner"))
    assert banner.text.startswith("1 edit did not apply")
    d.find_element(*by("conflict-link")).send_keys(Keys.ENTER)
    assert d.execute_script("return document.activeElement.id") == "conf-h"
    shot(d, "33-edit-conflicts")
    assert console_errors(d) == []


def _rerun_without(corr, gone: int) -> None:
    """A codebook re-run whose result is the fabricated one less asset ``gone``, published as the
    inventory publisher does (the scan's edits re-anchored onto it, conflicts recorded)."""
    import json
    import shutil

    from splatscan.infra import edits, layout
    from splatscan.infra.storage import get_tree

    app, sid = corr["app"], corr["sid"]
    out = corr["tmp"] / "rerun"
    shutil.rmtree(out, ignore_errors=True)
    get_tree(app.state.storage, layout.result_prefix(sid, corr["cb"]), out)
    doc = json.loads((out / "codebook.json").read_text())
    doc["objects"] = [o for o in doc["objects"] if o["id"] != gone]
    (out / "codebook.json").write_text(json.dumps(doc))
    groups = dict(np.load(out / "object_gaussians.npz"))
    np.savez(out / "object_gaussians.npz", **{k: v for k, v in groups.items() if int(k) != gone})
    from splatscan.scene import MaskRecord, ViewMasks

    for p in sorted((out / "masks").glob("*.json")):  # its masks and detections go with it
        vm = ViewMasks.read(p, unique_ids=False)
        ViewMasks(vm.view, vm.width, vm.height, [MaskRecord(m.id, m.label, m.rle, m.score) for m in vm.masks
                                                 if m.id != gone]).write(p)
    dets = json.loads((out / "detections.json").read_text())
    (out / "detections.json").write_text(json.dumps({v: [x for x in items if x["object"] != gone]
                                                     for v, items in dets.items()}))
    with app.state.sessions.begin() as s:
        job_id = publish_codebook_result(s, app.state.storage, sid, out, {"codebook": {"tau_object": 0.6}})
        edits.correct_job(s, sid, job_id, out)
    app.state.inventory_cache.drop_scan(sid)


@needs_browser
def test_checks_older_than_an_edit_offer_a_rerun(browser, server, edits_api, corr):
    """The small registered scan with inspection checks, then an edit: the checks' card says they
    judge the assets as they were and starts the register and the checks again."""
    from scenes import CHECKS_DOC, small_scan

    from splatscan.infra import records
    from splatscan.infra.db import Job

    d, (base, app, settings, tmp) = browser, server
    client, auth = corr["client"], corr["auth"]
    sid, cb = small_scan(client, app, settings, auth, tmp / "corr-checks")
    with app.state.sessions.begin() as s:
        checks_job = Job(scan_id=sid, stages=["checks"], params={}, status="succeeded")
        s.add(checks_job)
        s.flush()
        records.replace_checks(s, sid, cb, CHECKS_DOC, checks_job_id=checks_job.id)
    r = client.patch(f"/v1/scans/{sid}/assets/2", json={"label": "door"}, headers=auth)
    assert r.status_code == 200, r.text
    sign_in(d, base, corr["token"], f"/scans/{sid}")
    note = wait(d, lambda d: d.find_elements(*by("checks-edited")) and d.find_element(*by("checks-edited")), 15,
                "checks older than the edit")
    assert "edited after these checks ran (1 asset corrected)" in note.text
    d.find_element(*by("rerun-checks")).click()
    wait(d, lambda d: "Started" in d.find_element(*by("checks-edited")).text, 15, "job started")
    stages = d.execute_script("return [...document.querySelectorAll('#job-body li[data-stage]')]"
                              ".map(li => li.dataset.stage)")
    assert stages[0] == "register" and stages[-1] == "checks", stages
    assert console_errors(d) == []
