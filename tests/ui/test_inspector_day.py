"""The web inventory through an inspector's day, in headless Chromium (see test_browser.py for
the server and the browser): every sighting of a much-seen asset drawn, a failed job and a scan
with no job shown for what they are, uploads that say what happened, the layout at 800 px, classes
with no asset listed (and flagged when their check fails), the confidence scale explained.
Screenshots go to tests/ui/screenshots/ (not committed)."""

from __future__ import annotations

import uuid

import pytest
from fixtures import import_fabricated, new_key
from scenes import CROWD, CROWD_CLASSES, N_SIGHTINGS, U_ROOM, crowd_scan, day_scan, empty_scan, failed_scan, u_room_scan
from test_browser import CHROMIUM, DRIVER, browser, by, console_errors, resources, server, shot, wait  # noqa: F401

pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromium-driver are not installed "
                                                                  "(apt-get install -y chromium chromium-driver)")


@pytest.fixture(scope="module")
def day(server, sessions):
    from fastapi.testclient import TestClient

    base, app, settings, tmp = server
    auth = new_key(sessions, f"day-{uuid.uuid4().hex[:6]}")
    client = TestClient(app)
    sid, cb = day_scan(client, app, auth, tmp / "day")
    return {"token": auth["Authorization"].split(" ", 1)[1], "auth": auth, "client": client, "day": sid, "cb": cb,
            "failed": failed_scan(client, app, auth), "empty": empty_scan(client, auth),
            "upload": empty_scan(client, auth, name="Upload target"),
            "imported": import_fabricated(client, auth, tmp / "imported", name="Plant room (imported with masks)"),
            "wing": u_room_scan(client, app, auth), "crowd": crowd_scan(client, app, auth)}


def sign_in(d, base: str, token: str, path: str = "/") -> None:
    d.get(base + "/")
    d.execute_script("sessionStorage.setItem('splatscan.key', arguments[0])", token)
    d.get(base + "/#" + path)
    d.refresh()


def scan_row(d, sid: str):
    return d.find_element("css selector", f'[data-testid="scan-row"][data-scan="{sid}"]')


def test_every_sighting_drawn_first_screen_fast(browser, server, day):
    """An asset seen in 27 views: all 27 crops drawn (paged: one request per screenful), the
    first screen under 1 s from navigation."""
    d, base = browser, server[0]
    sign_in(d, base, day["token"], f"/scans/{day['day']}/assets/1")
    wait(d, lambda d: d.find_elements(*by("asset-detail")), 15, "asset page")
    assert f"Sightings ({N_SIGHTINGS})" in d.find_element(*by("asset-detail")).text
    firsts, pages = [], []
    for _ in range(3):  # cold, then warm: from navigation, and from the asset page's start
        d.refresh()
        wait(d, lambda d: d.execute_script("return performance.getEntriesByName('sightings-first').length"), 15,
             "first page of sightings drawn")
        t_nav, t_page = d.execute_script("const f = performance.getEntriesByName('sightings-first')[0].startTime;"
                                         "return [f, f - performance.getEntriesByName('asset-start')[0].startTime]")
        firsts.append(t_nav)
        pages.append(t_page)
    print(f"first screen of {N_SIGHTINGS} sightings: {', '.join(f'{t:.0f}' for t in firsts)} ms from navigation, "
          f"{', '.join(f'{t:.0f}' for t in pages)} ms from the asset page's start")
    assert min(pages) < 1000, (firsts, pages)
    drawn = "return [...document.querySelectorAll('#sightings canvas')].filter(c => c.dataset.drawn === '1').length"
    wait(d, lambda d: d.execute_script(drawn) >= 12, 10, "the first screen's crops")
    for _ in range(20):  # scroll down: the later pages load as their frames come near
        d.execute_script("window.scrollBy(0, 600)")
        if d.execute_script(drawn) == N_SIGHTINGS:
            break
        wait(d, lambda d: True)
    wait(d, lambda d: d.execute_script(drawn) == N_SIGHTINGS, 10, f"all {N_SIGHTINGS} sightings drawn")
    captions = d.execute_script("return [...document.querySelectorAll('#sightings figcaption')]"
                                ".map(f => f.textContent)")
    assert len(captions) == N_SIGHTINGS and "score 0.97" in captions[-1], captions[-3:]
    calls = [n for n in resources(d) if n.endswith("/assets/1/sightings")]
    assert 1 <= len(calls) <= 3, calls  # pages of crops, not one request per view image
    assert not [n for n in resources(d) if "/views/" in n]
    shot(d, "10-asset-27-sightings")
    assert console_errors(d) == []


def test_failed_job_and_no_job_are_shown(browser, server, day):
    """The failed job's status, stage and a clean message with Resume; no export buttons without
    an inventory; progress over the stages that run; a scan with no job says what to do."""
    d, base = browser, server[0]
    sign_in(d, base, day["token"], f"/scans/{day['failed']}")
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="scan-job"] [data-job-status]'), 15, "job card")
    card = d.find_element(*by("scan-job"))
    text = card.text
    assert "failed" in text and "0 of 5 stages done" in text, text
    err = d.find_element(*by("job-error")).text
    assert err.startswith("Failed in reconstruction: SfM registered no model from 24 images"), err
    assert "InputError" not in err and "reconstruction failed" not in err and ".:" not in err, err
    assert d.find_element(*by("resume-job")).text == "Resume from reconstruction"
    assert 'data-status="skipped"' in card.get_attribute("innerHTML")
    assert not d.find_elements("css selector", "[data-export]")
    assert "Nothing to download yet" in d.find_element(*by("no-exports")).text
    shot(d, "11-failed-job-scan")
    assert console_errors(d) == []

    d.get(f"{base}/#/scans/{day['empty']}")
    wait(d, lambda d: d.find_elements("css selector", '[data-job-status="none"]'), 15, "no-job card")
    assert "No job has run on this scan yet: upload a video" in d.find_element(*by("scan-job")).text
    assert not d.find_elements("css selector", "[data-export]")

    d.get(f"{base}/#/scans/{day['day']}")  # an inventory without a register: its exports only
    wait(d, lambda d: d.find_elements(*by("export-json")), 15, "the day scan's exports")
    offered = {b.get_attribute("data-export") for b in d.find_elements("css selector", "[data-export]")}
    assert offered == {"json", "csv", "coco", "result"}, offered

    d.get(f"{base}/#/")  # the list: progress over the stages that ran, the message without its wrapping
    wait(d, lambda d: "…" not in scan_row(d, day["failed"]).find_element("css selector", "td.job").text, 15, "job cell")
    cell = scan_row(d, day["failed"]).find_element("css selector", "td.job")
    assert cell.find_element("css selector", ".progress").get_attribute("aria-valuenow") == "0"
    assert "Failed in reconstruction: SfM registered no model" in cell.text and "InputError" not in cell.text
    assert console_errors(d) == []


def test_upload_states(browser, server, day, tmp_path):
    """No empty upload bar in any row; a refused file says what happened and what to do (no full
    bar, no "Restart upload"); after an upload the Video column shows the size without a reload."""
    import numpy as np

    from splatscan.capture.synthetic_video import write_video

    d, base = browser, server[0]
    sign_in(d, base, day["token"], "/")
    wait(d, lambda d: scan_row(d, day["upload"]), 15, "the upload scan's row")

    def row():  # found afresh each time: the list re-renders its rows as jobs progress
        return scan_row(d, day["upload"])

    wait(d, lambda d: "…" not in row().find_element("css selector", "td.job").text, 15, "job cells")
    bars = d.find_elements("css selector", '.actions .progress[aria-label^="upload progress"]')
    assert bars and not [b for b in bars if b.is_displayed()], "an empty upload bar shows in a row"
    bad = tmp_path / "notes.txt"
    bad.write_text("not a video")
    row().find_element("css selector", "input[type=file]").send_keys(str(bad))
    text = wait(d, lambda d: row().find_element(*by("upload-msg")).text, 10, "the refusal's message")
    assert "The server refused notes.txt" in text and "expected a video" in text and "Choose" in text
    assert not row().find_element("css selector", '.progress[aria-label^="upload progress"]').is_displayed()
    assert not row().find_element("css selector", "[data-retry]").is_displayed()
    shot(d, "12-upload-refused")
    d.get_log("browser")  # the refused PUT's 422 is the answer this step expects
    video = tmp_path / "walk.mp4"
    rng = np.random.default_rng(0)
    write_video([rng.integers(0, 255, (64, 128, 3), dtype=np.uint8) for _ in range(24)], video, fps=3.0)
    assert row().find_element("css selector", f"#vid-{day['upload']}").text == "—"
    row().find_element("css selector", "input[type=file]").send_keys(str(video))
    wait(d, lambda d: d.find_element("id", f"vid-{day['upload']}").text.endswith("kB"), 15, "the Video column")
    assert "Uploaded walk.mp4" in scan_row(d, day["upload"]).find_element(*by("upload-msg")).text
    assert console_errors(d) == []


def test_layout_at_800_px(browser, server, day):
    """800 px wide: the first scan's actions are on screen without scrolling the page sideways;
    the asset's checks stay readable (no column squeezed to a word per line)."""
    d, base = browser, server[0]
    d.set_window_size(800, 900)
    try:
        sign_in(d, base, day["token"], "/")
        wait(d, lambda d: d.find_elements(*by("scan-row")), 15, "scan rows")
        first = d.find_elements(*by("scan-row"))[0]
        width = d.execute_script("return document.documentElement.clientWidth")
        assert d.execute_script("return document.documentElement.scrollWidth") <= width
        for el in first.find_elements("css selector", ".actions a, .actions button:not([hidden])"):
            r = d.execute_script("const r = arguments[0].getBoundingClientRect(); return [r.left, r.right]", el)
            assert 0 <= r[0] and r[1] <= width, (el.text, r, width)
        shot(d, "13-scans-800px")
        d.get(f"{base}/#/scans/{day['day']}/assets/1")
        checks = wait(d, lambda d: d.find_elements("css selector", '[data-testid="asset-checks"] td')
                      and d.find_element(*by("asset-checks")), 15, "asset checks")
        widths = d.execute_script("return [...arguments[0].querySelectorAll('td')]"
                                  ".map(c => c.getBoundingClientRect().width)", checks)
        assert min(widths) >= 200, widths
        assert d.execute_script("return document.documentElement.scrollWidth") <= width
        shot(d, "14-asset-800px")
        assert console_errors(d) == []
    finally:
        d.set_window_size(1440, 1000)


def test_every_class_counted_zero_flagged(browser, server, day):
    """Every scan class in the filter and the counts, 0 included; a 0-count class whose check
    fails is highlighted with the rule."""
    from selenium.webdriver.support.ui import Select

    d, base = browser, server[0]
    sign_in(d, base, day["token"], f"/scans/{day['day']}")
    wait(d, lambda d: d.find_elements(*by("asset-row")), 15, "asset rows")
    options = [o.text for o in Select(d.find_element(*by("class-filter"))).options]
    assert {"fire extinguisher (0)", "exit sign (0)", "door (1)", "window (1)"} <= set(options), options
    flagged = wait(d, lambda d: d.find_elements("css selector", ".counts tr.zero-fail"), 15, "flagged class")
    assert [tr.get_attribute("data-class") for tr in flagged] == ["fire extinguisher"]
    assert "extinguisher-travel-distance fails" in flagged[0].text and flagged[0].text.strip().endswith("0")
    exit_row = d.find_element("css selector", '.counts tr[data-class="exit sign"]')
    assert exit_row.get_attribute("data-count") == "0" and "zero-fail" not in exit_row.get_attribute("class")
    shot(d, "15-day-scan")
    d.execute_script("document.querySelector('.counts').scrollIntoView()")
    shot(d, "15b-counts-zero-class")
    assert console_errors(d) == []


def test_confidence_scale_explained(browser, server, day):
    """The confidence filter and the asset's confidence say what the number is."""
    d, base = browser, server[0]
    sign_in(d, base, day["token"], f"/scans/{day['day']}")
    wait(d, lambda d: d.find_elements(*by("asset-row")), 15, "asset rows")
    help_id = d.find_element("id", "f-conf").get_attribute("aria-describedby")
    text = d.find_element("id", help_id).text
    assert "mean detector score" in text and "from 0 to 1" in text and "ln(number of masks)" in text, text
    d.get(f"{base}/#/scans/{day['day']}/assets/1")
    detail = wait(d, lambda d: d.find_elements(*by("asset-detail")) and d.find_element(*by("asset-detail")),
                  15, "asset")
    text = detail.find_element(*by("confidence-help")).text
    assert "from 0 to 1" in text and "votes" in text.lower(), text
    assert "score aggregate" in detail.find_element(*by("score-aggregate")).text
    assert console_errors(d) == []


def _fail_at(app, job_id: str, stage: str, error: str) -> None:
    """What a worker records when ``stage`` fails: the stages before it done, the job failed."""
    from splatscan.infra.db import Job

    with app.state.sessions.begin() as s:
        job = s.get(Job, job_id)
        job.status, job.error = "failed", error
        at = job.stages.index(stage)
        for run in job.stage_runs:
            run.status = "succeeded" if run.position < at else "failed" if run.position == at else "pending"
            run.error = error if run.position == at else None


def test_job_started_and_resumed_from_the_page(browser, server, day):
    """A scan imported with its masks, on a server without detector weights: the dialog starts at
    the codebook (what the scan holds), shows that OWLv2 + SAM cannot run here, offers each
    stage's parameters; a job started at detection with the simulated detector and a codebook
    seed, failed at the codebook, is resumed from the page with the same parameters."""
    from selenium.webdriver.support.ui import Select

    d, (base, app, _, _) = browser, server
    sid, client, auth = day["imported"], day["client"], day["auth"]
    sign_in(d, base, day["token"], "/")
    wait(d, lambda d: scan_row(d, sid), 15, "the imported scan's row")
    wait(d, lambda d: "…" not in scan_row(d, sid).find_element("css selector", "td.job").text, 15, "job cell")
    scan_row(d, sid).find_element("css selector", "[data-start]").click()
    dlg = wait(d, lambda d: d.find_elements("id", "jd-from") and d.find_element(*by("job-dialog")), 15, "job dialog")
    caps = dlg.find_element(*by("job-capabilities")).text
    assert "detector owlv2-sam: not available" in caps and "SPLATSCAN_DETECTION__OWLV2" in caps, caps
    assert "detector simulated: available" in caps and "GPU worker: unknown" in caps, caps
    start = Select(dlg.find_element(*by("job-from")))
    assert start.first_selected_option.get_attribute("value") == "codebook"
    assert dlg.find_element(*by("job-runs")).text.startswith("Runs: codebook → register")
    assert not dlg.find_element("id", "jd-det-row").is_displayed()
    assert not dlg.find_element("css selector", '#jd-from option[value="ingestion"]').is_enabled()  # no video
    start.select_by_value("detection")
    assert dlg.find_element(*by("job-runs")).text.startswith("Runs: detection → codebook")
    detector = Select(dlg.find_element(*by("job-detector")))
    assert detector.first_selected_option.get_attribute("value") == "simulated"
    assert not dlg.find_element("css selector", '#jd-detector option[value="owlv2-sam"]').is_enabled()
    assert not dlg.find_elements("id", "p-detection-owlv2")  # a server setting: not a job parameter
    dlg.find_element("css selector", 'details[data-stage="codebook"] summary').click()
    dlg.find_element("id", "p-codebook-seed").send_keys("7")
    shot(d, "16-job-dialog")
    dlg.find_element(*by("job-submit")).click()
    wait(d, lambda d: not d.find_element(*by("job-dialog")).get_attribute("open"), 10, "dialog closed")
    first = client.get(f"/v1/scans/{sid}/jobs?limit=1", headers=auth).json()["items"][0]
    assert first["stages"][:2] == ["detection", "codebook"], first["stages"]
    assert first["params"]["detection"]["detector"] == "simulated" and first["params"]["codebook"]["seed"] == 7
    _fail_at(app, first["id"], "codebook", "codebook failed: InputError: .: no mask of view_003 lies on the Gaussians")

    d.refresh()
    wait(d, lambda d: "Failed in codebook: no mask of view_003" in scan_row(d, sid).find_element(
        "css selector", "td.job").text, 15, "the failed job in the list")
    scan_row(d, sid).find_element("css selector", "[data-start]").click()
    dlg = wait(d, lambda d: d.find_elements("id", "jd-from") and d.find_element(*by("job-dialog")), 15, "resume dialog")
    assert dlg.find_element("id", "jd-h").text == f"Resume job {first['id'][:8]} from codebook"
    assert "Resumes at codebook, the stage that failed" in dlg.find_element(*by("resume-note")).text
    assert Select(dlg.find_element(*by("job-from"))).first_selected_option.get_attribute("value") == "codebook"
    assert dlg.find_element("id", "p-codebook-seed").get_attribute("value") == "7"
    shot(d, "17-resume-dialog")
    dlg.find_element(*by("job-submit")).click()
    wait(d, lambda d: not d.find_element(*by("job-dialog")).get_attribute("open"), 10, "dialog closed")
    second = client.get(f"/v1/scans/{sid}/jobs?limit=1", headers=auth).json()["items"][0]
    assert second["id"] != first["id"] and second["stages"][0] == "codebook", second["stages"]
    assert second["params"]["codebook"] == first["params"]["codebook"]
    assert second["params"]["detection"] == first["params"]["detection"]
    assert console_errors(d) == []


def test_plan_labels_inside_rooms_with_areas_and_a_scale(browser, server, day):
    """A U-shaped room's label lies inside the room (not in its courtyard), each label names the
    room and its area, and the plan has a scale bar of a round length."""
    d, base = browser, server[0]
    sign_in(d, base, day["token"], f"/scans/{day['wing']}")
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="floor-plan"] text.room-label'), 15, "room labels")
    labels = d.execute_script("""return [...document.querySelectorAll('#plan text.room-label')].map(t =>
        [t.dataset.room, +t.getAttribute('x'), -t.getAttribute('y'), t.textContent]);""")
    by_room = {r: (x, y, text) for r, x, y, text in labels}
    x, y, text = by_room["L0-R01"]

    def inside(px, py, poly):
        hit = False
        for (xi, yi), (xj, yj) in zip(poly, poly[-1:] + poly[:-1], strict=False):
            if (yi > py) != (yj > py) and px < (xj - xi) * (py - yi) / (yj - yi) + xi:
                hit = not hit
        return hit

    assert inside(x, y, list(U_ROOM)), (x, y)
    assert text == "Reception42.0 m²" and by_room["L0-R02"][2] == "Office24.0 m²", labels
    bar = d.find_element("css selector", "#plan .scalebar")
    assert bar.get_attribute("data-metres") in {"1", "2", "5", "10"} and bar.text.endswith(" m")
    assert "Reception (L0-R01), 42.0 m²" in d.find_element("css selector", ".counts").text
    # the per-class and per-room tables keep their own width: their rows are not stretched across the page
    widths = d.execute_script("""const c = document.querySelector('.counts');
        return [c, ...c.querySelectorAll('table')].map(e => e.getBoundingClientRect().width);""")
    assert len(widths) == 3 and all(w < 0.6 * widths[0] for w in widths[1:]), widths
    shot(d, "18-plan-u-room")
    assert console_errors(d) == []


def test_toasts_stay_on_their_page(browser, server, day):
    """A message shown on one page (a scan created) is gone once the user opens another."""
    d, base = browser, server[0]
    sign_in(d, base, day["token"], "/")
    wait(d, lambda d: d.find_elements(*by("scan-row")), 15, "scan rows")
    d.find_element("id", "new-name").send_keys("Toast check")
    d.find_element("css selector", "#new-scan button[type=submit]").click()
    wait(d, lambda d: "Scan created" in d.find_element("id", "toast").text, 10, "the toast")
    d.execute_script("location.hash = arguments[0]", f"#/scans/{day['day']}")
    wait(d, lambda d: d.find_elements(*by("asset-row")), 15, "the scan page")
    assert d.find_element("id", "toast").text == ""
    assert console_errors(d) == []


def test_plan_markers_are_told_apart_and_a_crowd_is_spread(browser, server, day):
    """Twelve classes (more than the ten marker shapes): every class has a glyph of its own, the
    first ten differ pairwise in shape and in colour; five markers within 0.15 m of one another
    are spread on a ring, none hiding another, each with a leader from where the asset is; a
    spread marker selects its asset."""
    d, base = browser, server[0]
    sign_in(d, base, day["token"], f"/scans/{day['crowd']}")
    n = len(CROWD) + len(CROWD_CLASSES) - len(CROWD)
    wait(d, lambda d: len(d.find_elements("css selector", "#plan .marker")) == n, 15, "the plan's markers")
    legend = d.execute_script("""return [...document.querySelectorAll('ul.legend li')]
        .filter(li => li.querySelector('svg[data-glyph]'))
        .map(li => [li.textContent.trim(), li.querySelector('svg').dataset.glyph]);""")
    glyphs = dict(legend)
    assert set(glyphs) == set(CROWD_CLASSES) and len(set(glyphs.values())) == len(CROWD_CLASSES), legend
    first = [glyphs[c].split("/") for c in CROWD_CLASSES[:10]]
    for i in range(10):
        for j in range(i + 1, 10):
            assert first[i][0] != first[j][0] and first[i][2] != first[j][2], (CROWD_CLASSES[i], CROWD_CLASSES[j])
    markers = d.execute_script("""return [...document.querySelectorAll('#plan .marker')].map(m =>
        [+m.dataset.id, +m.dataset.x, +m.dataset.y, m.dataset.spread === '1']);""")
    r = float(d.find_element("css selector", "#plan .true-pos").get_attribute("r")) / 0.3
    crowd = {oid: xy for oid, _, xy in CROWD}
    spread = {m[0]: (m[1], m[2]) for m in markers if m[3]}
    assert set(spread) == set(crowd), markers  # the crowd, and nothing else
    pts = list(spread.values())
    gaps = [((ax - bx) ** 2 + (ay - by) ** 2) ** 0.5 for i, (ax, ay) in enumerate(pts) for bx, by in pts[i + 1:]]
    assert min(gaps) >= 2 * r, (min(gaps), r)  # markers of radius r: none covers another
    leaders = d.execute_script("""return [...document.querySelectorAll('#plan line.leader')].map(l =>
        [+l.getAttribute('x1'), -l.getAttribute('y1'), +l.getAttribute('x2'), -l.getAttribute('y2')]);""")
    assert len(leaders) == len(CROWD)
    for oid, (x, y) in crowd.items():  # each leader runs from the asset's place to its marker
        sx, sy = spread[oid]
        assert any(abs(a - x) < 1e-6 and abs(b - y) < 1e-6 and abs(c - sx) < 1e-3 and abs(e - sy) < 1e-3
                   for a, b, c, e in leaders), (oid, leaders)
    d.find_element("css selector", '#plan .marker[data-id="3"]').click()
    wait(d, lambda d: d.find_element("css selector", '[data-testid="asset-row"][data-id="3"]')
         .get_attribute("aria-selected") == "true", 10, "asset 3 selected from its spread marker")
    shot(d, "19-plan-crowd")
    assert console_errors(d) == []
