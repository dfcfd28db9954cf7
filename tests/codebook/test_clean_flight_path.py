"""The cleaning's flight-path test: nothing solid stands where the aircraft flew."""

import numpy as np
import pytest

from splatscan.errors import InputError
from splatscan.scene import Camera, GaussianScene
from splatscan.scene.cleaning import CleanParams, classify_gaussians, flight_path, near_flight_path


def test_near_flight_path_measures_to_the_segments_and_not_across_gaps():
    path = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [9.0, 0, 0]])  # 2 -> 9 m: a gap
    pts = np.array([[0.5, 0.2, 0], [1.5, 0, 0.29], [0.5, 0.35, 0], [5.0, 0.0, 0], [9.0, 0.25, 0], [2.2, 0, 0]])
    got = near_flight_path(pts, path, clearance=0.3, max_gap=1.0)
    # between centres, within 0.3 m; beyond; in the gap (not joined); at a lone end; just past an end
    assert got.tolist() == [True, True, False, False, True, True]
    assert not near_flight_path(pts, path, clearance=0.0, max_gap=1.0).any()


def test_flight_path_keeps_the_view_order_and_one_centre_per_rig_frame():
    def cam(name, x):
        return Camera(name, 100, 100, 50.0, 50.0, 50.0, 50.0, np.eye(3), -np.array([x, 0.0, 0.0]))

    cams = {n: cam(n, x) for n, x in (("f0_a", 0.0), ("f0_b", 0.0), ("f1_a", 0.5), ("f1_b", 0.5), ("f2_a", 1.0))}
    np.testing.assert_allclose(flight_path(cams)[:, 0], [0.0, 0.5, 1.0])


def _corridor_with_lens_floaters(seed=0):
    """A 6 m wall 0.8 m beside a straight flight path, and floaters crowding the path (0.2-0.28 m
    off it, log-uniform like those at a lens): dense enough to hold each other up."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.arange(0, 6, 0.03), np.arange(0, 2, 0.03), indexing="ij")
    wall = np.stack([u.ravel(), np.full(u.size, 0.8), v.ravel()], 1)
    n = 3000
    along = rng.uniform(0, 6, n)
    r = 0.2 * (0.28 / 0.2) ** rng.uniform(0, 1, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    floaters = np.stack([along, r * np.cos(ang), 1.0 + r * np.sin(ang)], 1)
    pts = np.concatenate([wall, floaters])
    m = len(pts)
    scales = np.concatenate([np.full((len(wall), 3), 0.015) * [1, 0.1, 1], np.full((n, 3), 0.02)])
    opac = np.concatenate([np.full(len(wall), 0.9), rng.uniform(0.4, 0.8, n)])
    gs = GaussianScene.from_activated(pts, scales, np.tile([1, 0, 0, 0], (m, 1)), opac, np.full((m, 3), 0.6))
    path = np.stack([np.arange(0, 6.01, 0.25), np.zeros(25), np.ones(25)], 1)
    return gs, len(wall), path


def test_floaters_along_the_path_go_and_the_wall_beside_it_stays():
    gs, n_wall, path = _corridor_with_lens_floaters()
    alone = CleanParams(detach_floor=0.0)  # the test on its own (detachment finds these 0.5 m from the wall too)
    keep_before, _, _ = classify_gaussians(gs, alone)  # no cameras: the splat-only tests
    keep, isolated, report = classify_gaussians(gs, alone, path)
    assert keep_before[n_wall:].mean() > 0.5  # they hold each other up: isolation and support keep them
    assert not keep[n_wall:].any() and keep[:n_wall].all()
    assert report["on_flight_path"] == len(gs) - n_wall and report["flight_path_test"]
    assert isolated[n_wall:].all()  # what the cleaning picture shows as removed floaters


def test_the_flight_path_test_can_be_turned_off_and_refuses_negative_clearance():
    gs, n_wall, path = _corridor_with_lens_floaters()
    keep, _, report = classify_gaussians(gs, CleanParams(path_clearance=0.0, detach_floor=0.0), path)
    assert report["on_flight_path"] == 0 and not report["flight_path_test"] and keep[n_wall:].mean() > 0.5
    with pytest.raises(InputError, match="path_clearance"):
        CleanParams(path_clearance=-0.1)


def _ceiling_with_an_alarm_and_blobs(round_ceiling=False, seed=0):
    """A 4 x 4 m ceiling of flat discs at z = 2.5 (round ones with ``round_ceiling``), a 13 cm
    fire alarm of 6 round Gaussians (sigma 3 cm) under it, and 200 round blobs (8-14 cm, opacity
    0.4-0.8, not fog) 0.5-1.2 m below it, packed together."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.arange(0, 4, 0.03), np.arange(0, 4, 0.03), indexing="ij")
    ceiling = np.stack([u.ravel(), v.ravel(), np.full(u.size, 2.5)], 1)
    alarm = np.array([2.0, 2.0, 2.46]) + rng.normal(0, 0.02, (6, 3))
    blobs = np.stack([rng.uniform(1.5, 2.5, 200), rng.uniform(1.5, 2.5, 200), rng.uniform(1.3, 2.0, 200)], 1)
    pts = np.concatenate([ceiling, alarm, blobs])
    flat = [0.015, 0.015, 0.015] if round_ceiling else [0.015, 0.015, 0.0015]
    scales = np.concatenate([np.tile(flat, (len(ceiling), 1)), np.full((6, 3), 0.03),
                             rng.uniform(0.04, 0.07, (200, 1)) * np.ones((1, 3))])
    opac = np.concatenate([np.full(len(ceiling), 0.9), np.full(6, 0.9), rng.uniform(0.4, 0.8, 200)])
    gs = GaussianScene.from_activated(pts, scales, np.tile([1, 0, 0, 0], (len(pts), 1)), opac,
                                      np.full((len(pts), 3), 0.6))
    return gs, len(ceiling)


def test_blobs_in_mid_air_are_detached_and_an_alarm_on_the_ceiling_is_not():
    gs, n_ceiling = _ceiling_with_an_alarm_and_blobs()
    keep, isolated, report = classify_gaussians(gs, CleanParams())
    assert keep[: n_ceiling + 6].all()  # the ceiling and the alarm's round Gaussians, 4 cm under it
    assert not keep[n_ceiling + 6:].any() and isolated[n_ceiling + 6:].all()
    assert report["detach_test"] and report["detached"] == 200
    keep_off, _, _ = classify_gaussians(gs, CleanParams(detach_floor=0.0))
    assert keep_off[n_ceiling + 6:].mean() > 0.5  # packed and large: the other tests keep them


def test_a_splat_of_round_gaussians_has_no_surface_elements_and_keeps_its_blobs():
    gs, n_ceiling = _ceiling_with_an_alarm_and_blobs(round_ceiling=True)
    keep, _, report = classify_gaussians(gs, CleanParams())
    assert not report["detach_test"] and report["detached"] == 0 and keep[:n_ceiling].all()
