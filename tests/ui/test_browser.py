"""The web app in a real browser: headless Chromium through Selenium (Debian's chromium and
chromium-driver; .ci/run installs them). Sign in (a wrong key first), the scan list, a scan of
1000 assets (first paint, filters, table ↔ floor plan; no checks, so no request for them), an
asset (evidence, sightings; its inspection checks and its change since the baseline), the 3D view
(boxes drawn and clickable), an export download; accessibility basics; no console errors.
Screenshots of each page go to tests/ui/screenshots/ (CI artefacts, not committed)."""

from __future__ import annotations

import json
import shutil
import uuid
from pathlib import Path

import pytest
from fixtures import PG_URL, RecordingEnqueuer, new_key, served
from machine import core_share, scaled_budget_ms
from scenes import checks_and_change, large_scan, small_scan

from splatscan.infra.settings import Settings, StorageSettings

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER),
                                reason="chromium and chromium-driver are not installed (apt-get install -y chromium "
                                       "chromium-driver; .ci/run installs them)")
SHOTS = Path(__file__).parent / "screenshots"


@pytest.fixture(scope="module")
def server(pg_schema, sessions, tmp_path_factory):
    """(base URL, app, settings): the API with the web app, served by uvicorn in a thread."""
    from services.api.app import create_app

    tmp = tmp_path_factory.mktemp("web")
    settings = Settings(environment="test", database_url=PG_URL, database_schema=pg_schema[1],
                        storage=StorageSettings(backend="local", root=tmp / "objects"), work_dir=tmp / "work",
                        api_key_pepper="test-pepper", max_upload_bytes=4 * 1024 * 1024,
                        # one key drives a module's every page load within seconds, more than a person
                        # does (the limit itself: tests/reliability/test_security.py)
                        rate_limit_per_s=200.0, rate_limit_burst=600)
    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    with served(app) as base:
        yield base, app, settings, tmp


@pytest.fixture(scope="module")
def data(server, sessions):
    """The key (its token) and the two scans, made through the live server."""
    from fastapi.testclient import TestClient

    base, app, settings, tmp = server
    auth = new_key(sessions, f"web-{uuid.uuid4().hex[:6]}")
    client = TestClient(app)  # the same app and stores, without a second lifespan
    small = small_scan(client, app, settings, auth, tmp / "small")
    large = large_scan(client, app, auth)
    checks_and_change(app, *small, large[0])  # the large scan stands in as the small one's baseline
    return {"token": auth["Authorization"].split(" ", 1)[1], "small": small, "large": large}


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    downloads = tmp_path_factory.mktemp("downloads")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1440,1000",
                "--disable-gpu", "--no-first-run", "--disable-extensions", "--lang=en-GB"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    opts.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                           "download.prompt_for_download": False})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    driver.set_page_load_timeout(30)
    driver.downloads = downloads
    SHOTS.mkdir(exist_ok=True)
    yield driver
    driver.quit()


def wait(driver, cond, timeout=10.0, what="condition"):
    """``cond`` true within ``timeout`` seconds of a quiet machine (scaled by the load now,
    tests/timing); an element the page re-rendered meanwhile is looked for again."""
    from selenium.common.exceptions import StaleElementReferenceException, TimeoutException
    from selenium.webdriver.support.ui import WebDriverWait

    from tests.timing import scaled

    try:
        waiter = WebDriverWait(driver, scaled(timeout), poll_frequency=0.05,
                               ignored_exceptions=(StaleElementReferenceException,))
        return waiter.until(lambda d: cond(d), message=what)
    except TimeoutException:
        main = driver.execute_script("return document.getElementById('main')?.innerText.slice(0, 600)")
        raise TimeoutException(f"{what}; page: {main!r}; console: {driver.get_log('browser')}") from None


def by(testid: str) -> tuple[str, str]:
    return ("css selector", f'[data-testid="{testid}"]')


def console_errors(driver) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def resources(driver) -> list[str]:
    """The paths the page has fetched (its performance entries)."""
    return driver.execute_script("return performance.getEntriesByType('resource').map(e => new URL(e.name).pathname)")


def shot(driver, name: str) -> None:
    driver.save_screenshot(str(SHOTS / f"{name}.png"))


UNLABELLED = """
return [...document.querySelectorAll('input, select, button, textarea, canvas[tabindex]')]
  .filter(e => !e.closest('[hidden]'))
  .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label') && !e.getAttribute('aria-labelledby')
               && !(e.tagName === 'BUTTON' && e.textContent.trim()))
  .map(e => e.outerHTML.slice(0, 120));
"""


def tab_reaches(driver, selectors: list[str], presses: int = 60) -> dict[str, bool]:
    from selenium.webdriver.common.keys import Keys

    driver.execute_script("document.activeElement && document.activeElement.blur(); window.scrollTo(0, 0);")
    body = driver.find_element("css selector", "body")
    body.send_keys(Keys.TAB)
    found = {s: False for s in selectors}
    focused = "return document.activeElement && document.activeElement.matches(arguments[0])"
    for _ in range(presses):
        for s in selectors:
            if driver.execute_script(focused, s):
                found[s] = True
        if all(found.values()):
            break
        driver.switch_to.active_element.send_keys(Keys.TAB)
    return found


def test_inspector_workflow(browser, server, data):
    from selenium.webdriver.support.ui import Select

    d, (base, _app, _, _) = browser, server
    d.get(base + "/")
    # -- sign-in: a wrong key says so; the right one lists the organisation's scans
    wait(d, lambda d: d.find_elements(*by("key-input")), what="sign-in form")
    assert tab_reaches(d, ['[data-testid="key-input"]', '[data-testid="sign-in"]'], 10) == \
        {'[data-testid="key-input"]': True, '[data-testid="sign-in"]': True}
    d.find_element(*by("key-input")).send_keys("ss_wrong_key")
    d.find_element(*by("sign-in")).click()
    wait(d, lambda d: "Wrong key" in d.find_element("id", "signin-msg").text, what="wrong-key message")
    assert d.execute_script("return sessionStorage.getItem('splatscan.key')") is None
    shot(d, "01-sign-in-wrong-key")
    d.get_log("browser")  # the refused probe's 401 is the expected answer, not a page error
    d.find_element(*by("key-input")).clear()
    d.find_element(*by("key-input")).send_keys(data["token"])
    d.find_element(*by("sign-in")).click()
    rows = wait(d, lambda d: len(d.find_elements(*by("scan-row"))) == 2 and d.find_elements(*by("scan-row")),
                what="two scan rows")
    wait(d, lambda d: all("…" not in r.find_element("css selector", "td.job").text for r in rows), what="job cells")
    assert d.execute_script("return sessionStorage.getItem('splatscan.key')") == data["token"]
    assert d.execute_script(UNLABELLED) == []
    shot(d, "02-scans")

    # -- the 1000-asset scan: first paint under 1 s (warm: the second visit), filters, table <-> plan
    large, _ = data["large"]
    paints, shares = [], [core_share()]
    d.get(f"{base}/#/scans/{large}")
    for _ in range(2):  # a full page load each time: the clock starts at navigation
        d.refresh()
        wait(d, lambda d: d.execute_script("return document.body.dataset.scanPaintMs"), 15, "scan painted")
        paints.append(d.execute_script("return performance.getEntriesByName('scan-painted')[0].startTime"))
        d.execute_script("delete document.body.dataset.scanPaintMs")
        shares.append(core_share())
    # 1 s with a core free; a loaded machine (CI beside other jobs) gives the browser less of one
    budget = scaled_budget_ms(1000, shares)
    print(f"first paint of the 1000-asset scan page: {paints[0]:.0f} ms cold, {paints[1]:.0f} ms warm "
          f"(budget {budget:.0f} ms: a core share of {min(shares):.2f})")
    assert min(paints) < budget, (paints, shares)
    assert len(d.find_elements(*by("asset-row"))) == 1000
    assert len(d.find_elements("css selector", '[data-testid="floor-plan"] .marker')) == 1000
    assert len(d.find_elements("css selector", '[data-testid="floor-plan"] polygon.room')) == 8
    counts = d.find_element("css selector", ".counts").text
    assert "Per class" in counts and "Per room" in counts and "Meeting room" in counts
    assert d.execute_script(UNLABELLED) == []
    reach = tab_reaches(d, ['[data-testid="class-filter"]', "#f-room", "#f-conf", "#f-text",
                            '[data-testid="asset-row"]'], 40)
    assert all(reach.values()), reach
    # colour is never the only carrier of class: text in the table, a distinct shape per class
    shapes = d.execute_script("""return [...document.querySelectorAll('.legend li')]
        .filter(li => li.querySelector('svg [fill]'))
        .map(li => [li.textContent.trim(), li.querySelector('svg [fill]').outerHTML.replace(/fill="[^"]*"/, '')]);""")
    assert len(shapes) == 6 and len({s for _, s in shapes}) == 6, shapes
    assert all(r.text.split()[1] for r in d.find_elements(*by("asset-row"))[:20])
    shot(d, "03-scan-1000-assets")

    shown_rows = """return [...document.querySelectorAll('[data-testid="asset-row"]')].filter(r => !r.hidden)
        .map(r => [r.dataset.id, ...[...r.cells].map(c => c.textContent.trim())]);"""
    Select(d.find_element(*by("class-filter"))).select_by_value("door")
    shown = d.execute_script(shown_rows)
    assert shown and all(r[2] == "door" for r in shown), shown[:5]
    assert len(d.find_elements("css selector", '[data-testid="floor-plan"] .marker')) == len(shown)
    Select(d.find_element("id", "f-room")).select_by_value("L0-R05")
    shown = d.execute_script(shown_rows)
    assert shown and all(r[4] == "Meeting room" and r[2] == "door" for r in shown), shown[:5]
    d.execute_script("const e = document.getElementById('f-conf'); "
                     "e.value = '0.75'; e.dispatchEvent(new Event('input'))")
    shown = d.execute_script(shown_rows)
    assert shown and all(float(r[3]) >= 0.75 for r in shown), shown[:5]
    first = shown[0][0]
    search = d.find_element("id", "f-text")
    search.send_keys(first)
    wait(d, lambda d: first in [r[0] for r in d.execute_script(shown_rows)], what="search result")
    search.clear()
    d.execute_script("document.getElementById('f-text').dispatchEvent(new Event('input'))")
    # select in the table -> highlighted on the map; select on the map -> highlighted in the table
    row = next(r for r in d.find_elements(*by("asset-row")) if r.is_displayed())
    row.find_elements("css selector", "td")[1].click()
    oid = row.get_attribute("data-id")
    assert row.get_attribute("aria-selected") == "true"
    assert d.find_element("css selector", f'[data-testid="floor-plan"] .marker[data-id="{oid}"]').get_attribute(
        "class") == "marker selected"
    other = [m for m in d.find_elements("css selector", '[data-testid="floor-plan"] .marker')
             if m.get_attribute("data-id") != oid][0]
    oid2 = other.get_attribute("data-id")
    d.execute_script("arguments[0].dispatchEvent(new MouseEvent('click', {bubbles: true}))", other)
    assert d.find_element("css selector", f'[data-testid="asset-row"][data-id="{oid2}"]').get_attribute(
        "aria-selected") == "true"
    assert row.get_attribute("aria-selected") == "false"
    shot(d, "04-scan-filtered")
    assert console_errors(d) == []
    assert not d.find_element(*by("scan-checks")).is_displayed()
    assert not [n for n in resources(d) if n.endswith("/checks")]
    # its asset page: no checks to list, none asked for (a 409 would be a console error)
    d.get(f"{base}/#/scans/{large}/assets/{oid}")
    wait(d, lambda d: d.find_elements(*by("asset-checks")), what="large scan's asset page")
    assert "No inspection checks" in d.find_element(*by("asset-checks")).text
    assert "no baseline comparison" in d.find_element(*by("asset-change")).text
    assert not [n for n in resources(d) if n.endswith("/checks")], resources(d)
    assert console_errors(d) == []

    # -- the small scan: rooms, camera path; an asset with its evidence and sightings
    small, _ = data["small"]
    d.get(f"{base}/#/scans/{small}")
    wait(d, lambda d: len(d.find_elements(*by("asset-row"))) == 3, what="3 asset rows")
    wait(d, lambda d: d.find_elements("css selector", '[data-testid="floor-plan"] polyline.path'), what="camera path")
    summary = wait(d, lambda d: d.find_element(*by("scan-checks")).is_displayed()
                   and d.find_element(*by("scan-checks")), what="checks summary")
    rules = {tr.get_attribute("data-rule"): tr.text for tr in summary.find_elements("css selector", "tr[data-rule]")}
    assert set(rules) == {"extinguisher-mounting-height", "extinguisher-obstruction", "exit-sign-visible"}, rules
    assert "1 of 3 rules fail" in summary.text
    assert rules["extinguisher-mounting-height"].split()[-2:] == ["1", "0"]  # failures, cannot decide
    assert "cannot decide" in rules["exit-sign-visible"]
    shot(d, "05-scan-small")
    d.find_element("css selector", '[data-testid="asset-row"][data-id="1"] a').click()
    detail = wait(d, lambda d: d.find_elements(*by("asset-detail")) and d.find_element(*by("asset-detail")),
                  what="asset detail")
    text = detail.text
    for part in ("Asset 1: door", "L0-R01", "0.60 m × 0.30 m × 0.40 m", "yaw 12.5°", "0" + "1".zfill(21),
                 "Sightings (2)", "No inspection checks", "no baseline comparison"):
        assert part in text, part
    assert d.find_element(*by("asset-checks")).text.endswith("No inspection checks involve this asset.")
    assert "/checks" in {n[-7:] for n in resources(d)}  # the result has checks: asked for
    wait(d, lambda d: d.execute_script("const i = document.getElementById('crop'); "
                                       "return i && i.complete && i.naturalWidth > 0"),
         what="evidence crop")
    wait(d, lambda d: d.execute_script("return [...document.querySelectorAll('#sightings canvas')]"
                                       ".every(c => c.dataset.drawn === '1')"),
         what="sightings drawn")
    assert d.execute_script(UNLABELLED) == []
    shot(d, "06-asset")
    assert console_errors(d) == []

    # -- asset 3: a failed and a passed check with measured values; moved since the baseline
    d.get(f"{base}/#/scans/{small}/assets/3")
    checks = wait(d, lambda d: d.find_elements(*by("asset-checks")) and d.find_element(*by("asset-checks")),
                  what="asset 3's checks")
    rows = {tr.get_attribute("data-rule"): (tr.get_attribute("data-status"), tr.text)
            for tr in checks.find_elements("css selector", "tr[data-rule]")}
    assert set(rows) == {"extinguisher-mounting-height", "extinguisher-obstruction"}, rows
    status, row = rows["extinguisher-mounting-height"]
    assert status == "fail" and "fail" in row and "top_m: 1.90" in row and "max_top_m: 1.53" in row and "major" in row
    assert "Extinguisher top at most 1.53 m" in row and "NFPA 10 6.1.3.8.1" in row
    status, row = rows["extinguisher-obstruction"]
    assert status == "pass" and "hidden_share: 0.05" in row and "minor" in row
    change = wait(d, lambda d: d.find_element(*by("asset-change")), what="asset 3's change")
    assert "moved 0.80 m since baseline asset 12" in change.text, change.text
    assert d.execute_script(UNLABELLED) == []
    shot(d, "06b-asset-checks-change")
    d.get(f"{base}/#/scans/{small}/assets/2")
    wait(d, lambda d: d.find_elements(*by("asset-change")), what="asset 2's change")
    assert "unchanged since baseline asset 7" in d.find_element(*by("asset-change")).text
    assert "No inspection checks involve this asset" in d.find_element(*by("asset-checks")).text
    assert console_errors(d) == []

    # -- 3D: points and boxes (no WebGL needed); a box click selects the asset in the table
    d.get(f"{base}/#/scans/{small}")
    wait(d, lambda d: len(d.find_elements(*by("asset-row"))) == 3)
    d.find_element("id", "tab-3d").click()
    view = wait(d, lambda d: d.find_elements(*by("view-3d")) and d.find_element(*by("view-3d")), what="3D view")
    wait(d, lambda d: view.get_attribute("data-ready") == "1" and json.loads(view.get_attribute("data-hits") or "[]"),
         what="3D boxes drawn")
    assert "Gaussian centres" in view.text
    hit = json.loads(view.get_attribute("data-hits"))[0]
    canvas = view.find_element("css selector", "canvas.pts")
    from selenium.webdriver.common.action_chains import ActionChains

    rect = d.execute_script("const r = arguments[0].getBoundingClientRect(); return [r.width, r.height]", canvas)
    ActionChains(d).move_to_element_with_offset(canvas, int(hit["x"] - rect[0] / 2), int(hit["y"] - rect[1] / 2)) \
        .click().perform()
    wait(d, lambda d: view.get_attribute("data-selected") is not None, what="box selected")
    sel = view.get_attribute("data-selected")
    assert d.find_element("css selector", f'[data-testid="asset-row"][data-id="{sel}"]').get_attribute(
        "aria-selected") == "true"
    assert d.execute_script(UNLABELLED) == []
    shot(d, "07-3d")
    assert console_errors(d) == []

    # -- a download of an export (the bearer key goes with it; the file lands in the browser's folder)
    d.find_element("id", "tab-plan").click()
    d.find_element(*by("export-json")).click()
    wait(d, lambda d: "Downloaded" in d.find_element("id", "dl-msg").text, what="download message")
    files = wait(d, lambda d: [p for p in Path(d.downloads).iterdir() if p.suffix == ".json"], what="downloaded file")
    doc = json.loads(files[0].read_text())
    items = doc if isinstance(doc, list) else doc.get("assets", doc.get("items"))
    assert len(items) == 3 and {a["label"] for a in items} == {"door", "window", "fire extinguisher"}
    assert console_errors(d) == []


def test_signed_out_page_reads_nothing(browser, server, data):
    """Without a key the page shows the sign-in form and asks the API nothing."""
    d, (base, *_) = browser, server
    d.get(base + "/health")  # same origin, no app: nothing in flight
    d.execute_script("sessionStorage.clear()")
    d.get_log("browser")
    d.get(base + f"/#/scans/{data['large'][0]}")
    wait(d, lambda d: d.find_elements(*by("key-input")), what="sign-in form")
    assert not d.find_elements(*by("asset-row"))
    names = d.execute_script("return performance.getEntriesByType('resource').map(e => new URL(e.name).pathname)")
    assert not [n for n in names if n.startswith("/v1/")], names
    assert console_errors(d) == []
