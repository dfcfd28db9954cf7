"""The 3D view in headless Chromium (software WebGL: SwiftShader): the demo's splat (263 000
Gaussians, a 65 MB PLY) drawn in two passes, a first picture within 5 s of the click (scaled by
the core share, tests/ui/machine.py), the page answering the driver all the while, the camera at
the capture camera that saw the selected door, looking at it; boxes behind a wall not drawn and
labels that do not overlap. Screenshots go to tests/ui/screenshots/ (not committed)."""

from __future__ import annotations

import json
import time
import uuid

import numpy as np
import pytest
from fixtures import new_key
from machine import core_share, scaled_budget_ms
from scenes import OCCLUDED_ASSETS, demo_splat_scan, walled_scan
from test_browser import CHROMIUM, DRIVER, browser, by, console_errors, resources, server, shot, wait  # noqa: F401
from test_inspector_day import sign_in

pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromium-driver are not installed "
                                                                  "(apt-get install -y chromium chromium-driver)")
VIEW = "document.querySelector('[data-testid=\"view-3d\"]')"


@pytest.fixture(scope="module")
def scenes(server, sessions):
    from fastapi.testclient import TestClient

    base, app, settings, tmp = server
    auth = new_key(sessions, f"view3d-{uuid.uuid4().hex[:6]}")
    client = TestClient(app)
    demo, door = demo_splat_scan(client, app, auth, tmp / "view3d")
    return {"token": auth["Authorization"].split(" ", 1)[1], "demo": demo, "door": door,
            "walled": walled_scan(client, app, auth, tmp / "view3d")}


def _dataset(d, key: str):
    return d.execute_script(f"return {VIEW}?.dataset[arguments[0]] ?? null", key)


def _project(cam: dict, up: int, points) -> np.ndarray:
    """Screen positions (CSS px) of world ``points`` through the view's camera (its data-camera)."""
    f, eye = np.array(cam["f"]), np.array(cam["eye"])
    world_up = np.eye(3)[up]
    r = np.cross(f, world_up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(points, float) - eye
    zc = d @ f
    s = cam["focal"] / zc
    return np.stack([cam["width"] / 2 + s * (d @ r), cam["height"] / 2 - s * (d @ u), zc], 1)


def test_splat_first_picture_fitted_and_responsive(browser, server, scenes):
    """The demo's splat: at the capture camera that saw the door best, looking at it (its box on
    screen, not behind a wall); after the click a decimated first pass fills most of the view
    within 5 s (scaled), then every Gaussian; the driver's calls answered within 1 s (scaled)
    all the while; the splat comes as the compact binary (no 65 MB PLY in the browser)."""
    d, base = browser, server[0]
    sign_in(d, base, scenes["token"], f"/scans/{scenes['demo']}?view=3d&asset={scenes['door']}")
    wait(d, lambda d: _dataset(d, "ready") == "1" and _dataset(d, "focusRect"), 60, "the 3D view at the door")
    cam, rect = json.loads(_dataset(d, "camera")), json.loads(_dataset(d, "focusRect"))
    assert 0 <= rect[0] < rect[2] <= cam["width"] and 0 <= rect[1] < rect[3] <= cam["height"], (rect, cam)
    hits = {h["id"]: h for h in json.loads(_dataset(d, "hits"))}
    assert hits[scenes["door"]]["shown"] >= 0.5, hits.get(scenes["door"])  # its edges in front of the Gaussians
    shares = [core_share()]
    d.find_element("css selector", 'button[data-mode="splat"]').click()
    t0, calls = time.perf_counter(), []
    while True:  # the driver keeps asking; each answer's wait is what a user's click would wait
        t = time.perf_counter()
        first, full = d.execute_script(f"const v = {VIEW}; return [v.dataset.firstPictureMs, v.dataset.fullPictureMs]")
        calls.append(time.perf_counter() - t)
        if full:
            break
        assert time.perf_counter() - t0 < 180, f"no full splat after 180 s (first picture: {first})"
        time.sleep(0.05)
    shares.append(core_share())
    budget, answer = scaled_budget_ms(5000, shares), scaled_budget_ms(1000, shares)
    cover = float(_dataset(d, "firstCoverage")), float(_dataset(d, "fullCoverage"))
    print(f"demo splat ({_dataset(d, 'splatCount')} Gaussians): first picture {first} ms (budget {budget:.0f} ms, "
          f"core share {min(shares):.2f}), {cover[0]:.0%} of the view; all of it {full} ms, {cover[1]:.0%}; "
          f"the driver's slowest answer while loading {max(calls) * 1000:.0f} ms of {len(calls)} "
          f"(budget {answer:.0f} ms)")
    assert int(first) < budget, (first, budget)
    assert max(calls) * 1000 < answer, sorted(calls)[-5:]
    assert cover[0] > 0.5 and cover[1] > 0.5, cover  # the scan fills the view: no black area, no wall close-up
    assert _dataset(d, "splatStage") == "full"
    fetched = resources(d)
    assert [n for n in fetched if n.endswith("/splat")] and not [n for n in fetched if n.endswith(".ply")], fetched
    assert json.loads(_dataset(d, "focusRect")) == rect  # the door's box drawn over the splat, where it was
    shot(d, "20-splat-demo")
    assert console_errors(d) == []


def test_boxes_behind_a_wall_hidden_and_labels_apart(browser, server, scenes):
    """From the camera that saw asset 1, asset 2 (a window) is behind a wall: none of its box is
    drawn and it cannot be picked; the other boxes are drawn, each labelled, no two labels overlap."""
    d, base = browser, server[0]
    sign_in(d, base, scenes["token"], f"/scans/{scenes['walled']}?view=3d&asset=1")
    wait(d, lambda d: _dataset(d, "ready") == "1" and _dataset(d, "focusRect"), 30, "the 3D view at asset 1")
    cam = json.loads(_dataset(d, "camera"))
    assert cam["eye"] == pytest.approx([0.0, 0.3, 1.2], abs=1e-3)  # the camera of asset 1's best sighting
    shot(d, "21-3d-wall")
    hits = {h["id"]: h for h in json.loads(_dataset(d, "hits"))}
    assert 2 not in hits and {1, 3, 4, 5} <= set(hits), hits

    def pixels_of(oid: int, rgb: tuple[int, int, int]) -> int:
        _, _, c, h = next(a for a in OCCLUDED_ASSETS if a[0] == oid)
        corners = np.array(c) + h * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        q = _project(cam, 2, corners)
        x0, y0, x1, y1 = (int(v) for v in (q[:, 0].min() - 2, q[:, 1].min() - 2, q[:, 0].max() + 3,
                                           q[:, 1].max() + 3))
        return d.execute_script("""const [x0, y0, x1, y1, r, g, b] = arguments;
            const c = document.querySelector('[data-testid="view-3d"] canvas.pts'), k = c.width / c.clientWidth;
            const px = c.getContext('2d').getImageData(x0 * k, y0 * k, (x1 - x0) * k, (y1 - y0) * k).data;
            let n = 0; for (let i = 0; i < px.length; i += 4)
              if (Math.abs(px[i] - r) + Math.abs(px[i + 1] - g) + Math.abs(px[i + 2] - b) < 60) n++;
            return n;""", x0, y0, x1, y1, *rgb)

    assert pixels_of(3, (44, 160, 44)) > 20  # a box in front of the wall: its class colour is there (the probe works)
    assert pixels_of(2, (214, 39, 40)) == 0  # the window's red: nowhere in its box's place on the wall
    labels = json.loads(_dataset(d, "labels"))
    assert {lab["id"] for lab in labels} == {1, 3, 4, 5}, labels
    for i, a in enumerate(labels):
        for b in labels[i + 1:]:
            ra, rb = a["rect"], b["rect"]
            assert ra[2] <= rb[0] or rb[2] <= ra[0] or ra[3] <= rb[1] or rb[3] <= ra[1], (a, b)
    assert console_errors(d) == []
