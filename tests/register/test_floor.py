"""The floor: the lowest large horizontal surface under the cameras that the walls stand on,
on every generator preset and on a dense office whose desk tops outnumber the floor in view."""

from __future__ import annotations

import numpy as np
import pytest

from splatscan.errors import InputError
from splatscan.register.floor import CEILING, FLOOR, FURNITURE, choose_floors
from splatscan.register.frame import SurfaceSamples, find_frame
from splatscan.register.params import RegisterParams
from splatscan.register.rooms import find_storeys, storey_at
from splatscan.synthetic.artifacts import floor_mostly_hidden
from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians
from splatscan.synthetic.scenes import build_scene


def splat_of(scene, seed: int):
    spec = scene.size
    config = GaussianConfig(spacing=spec.gaussian_spacing, floater_fraction=spec.floater_fraction)
    return sample_gaussians(scene, config, np.random.default_rng([seed, 5]))




def register_storeys(gaussians, cameras):
    frame, samples, centres = find_frame(gaussians, {c.name: c for c in cameras}, RegisterParams(), synthetic=True)
    samples_b = SurfaceSamples(samples.rows, frame.to_building(samples.means),
                               samples.normals @ (frame.matrix[:3, :3] / frame.scale).T,
                               samples.areas * frame.scale ** 2)
    return frame, find_storeys(samples_b, frame.to_building(centres), RegisterParams().min_storey_height_m)


def object_centres_z(scene) -> np.ndarray:
    return np.array([0.5 * (scene.caster.prims[o.prims][:, 3].min() + scene.caster.prims[o.prims][:, 6].max())
                     for o in scene.objects if o.prims])


@pytest.mark.parametrize("preset", ["corridor", "office", "offices", "storeys"])
def test_the_floor_of_every_storey_of_every_preset(preset):
    scene = build_scene(preset, "small", 1)
    gaussians, _ = splat_of(scene, 1)
    frame, storeys = register_storeys(gaussians, scene.cameras)
    assert [s.id for s in storeys] == [s.id for s in scene.storeys]
    for got, true in zip(storeys, scene.storeys, strict=False):
        assert abs(got.elevation - true.elevation) < 0.05, (preset, got, true)
        assert got.floor["chosen"]["kind"] == FLOOR and got.floor["chosen"]["cameras_above"] > 0
    assert abs(frame.matrix[2, 3]) < 0.05  # the world's floor z = 0 is the building's z = 0
    assert frame.floor_evidence["chosen"]["height"] == pytest.approx(0.0, abs=0.05)
    assert 1.0 < frame.floor_evidence["capture_height_median"] < 2.0
    assert all(storey_at(z, storeys) is not None for z in object_centres_z(scene))


def test_a_dense_office_floor_is_not_its_desk_tops():
    scene = build_scene("dense-office", "tiny", 0)
    gaussians, g_obj = splat_of(scene, 0)
    gaussians = floor_mostly_hidden(scene, gaussians, g_obj)
    frame, storeys = register_storeys(gaussians, scene.cameras)
    assert len(storeys) == 1 and abs(storeys[0].elevation) < 0.05, storeys
    assert abs(frame.matrix[2, 3]) < 0.05
    layers = {round(x["height"], 1): x["kind"] for x in storeys[0].floor["layers_considered"]}
    assert layers[0.7] in (FURNITURE, CEILING)  # the desk tops: considered, and said why not
    # every object, the trash cans and desks under the 0.76 m tops too, lies in the storey
    assert all(storey_at(z, storeys) is storeys[0] for z in object_centres_z(scene))


def test_the_desk_tops_are_no_floor_even_where_the_floor_is_gone():
    scene = build_scene("dense-office", "tiny", 0)
    gaussians, g_obj = splat_of(scene, 0)
    no_floor = gaussians.subset(gaussians.means[:, 2] > 0.2)  # the floor and what stands low on it
    with pytest.raises(InputError, match="no floor found.*walls continue below it"):
        register_storeys(no_floor, scene.cameras)


def test_a_floor_layer_has_walls_above_and_none_below():
    scene = build_scene("storeys", "tiny", 0)
    gaussians, _ = splat_of(scene, 0)
    from splatscan.register.frame import surface_samples

    s = surface_samples(gaussians)
    centres = np.array([c.center for c in scene.cameras])
    choice = choose_floors(s, np.array([0.0, 0, 1]), centres)
    kinds = {round(x.height, 1): x.kind for x in choice.layers}
    upper = scene.storeys[1]
    assert kinds[0.0] == FLOOR and kinds[round(upper.elevation, 1)] == FLOOR
    assert kinds[round(scene.storeys[0].height, 1)] == CEILING  # the lower storey's ceiling under the slab
