"""`splatscan run --demo` end to end with the register: the exports are written and the report,
opened in headless Chromium, shows the rooms (floor plan, names, areas) and links each asset
row to its evidence crop."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "run"
    res = subprocess.run([sys.executable, "-m", "splatscan", "run", "--demo", "--size", "tiny", "--out", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out


def test_the_demo_writes_every_export(demo):
    from splatscan.register.model import read_register

    exports = demo / "exports"
    reg = read_register(demo / "result")
    assert (exports / "register.ifc").stat().st_size > 1000
    assert (exports / "register.xlsx").is_file() and (exports / "register.csv").is_file()
    assert {p.name for p in (exports / "geojson").iterdir()} >= {f"{s.id}.geojson" for s in reg.storeys}
    assert len(list((exports / "ply").glob("*.ply"))) == len(reg.assets)
    assert (exports / "cobie-csv" / "Component.csv").is_file()


@pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromium-driver are not installed "
                    "(apt-get install -y chromium chromium-driver; .ci/run installs them)")
def test_the_report_shows_rooms_and_evidence_in_a_browser(demo):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    from splatscan.register.model import read_register

    reg = read_register(demo / "result")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1400,1000"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        driver.get((demo / "report.html").resolve().as_uri())
        heads = driver.execute_script("return [...document.querySelectorAll('h2')].map(h => h.textContent)")
        assert "Rooms" in heads and "Asset inventory" in heads
        plan = driver.execute_script("const i = document.getElementById('floorplan'); "
                                     "return i && i.complete ? i.naturalWidth : 0")
        assert plan > 300
        rooms = driver.execute_script("return [...document.querySelectorAll('#rooms tr.room td:first-child')]"
                                      ".map(td => td.textContent)")
        assert rooms == [r.name for r in reg.rooms]
        links = driver.execute_script("return [...document.querySelectorAll('#assets tr.asset a.evidence')]"
                                      ".map(a => a.href)")
        assert len(links) == sum(1 for a in reg.assets if a.best_view and a.best_view.crop)
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
        driver.get(links[0])  # the crop the first row links opens as an image
        width = driver.execute_script("const i = document.images[0]; return i && i.complete ? i.naturalWidth : 0")
        assert width >= 32
    finally:
        driver.quit()
