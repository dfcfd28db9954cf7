"""``build_scene(preset, size, seed)``: a seeded synthetic indoor scene with its cameras."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from splatscan.capture.rig import panorama_rotations, pinhole_intrinsics, view_name
from splatscan.errors import InputError
from splatscan.scene import Camera
from splatscan.synthetic.builder import SceneObject
from splatscan.synthetic.buildings import dense_office_layout, offices_layout, storeys_layout
from splatscan.synthetic.layouts import CORRIDOR_CLASSES, OFFICE_CLASSES, corridor_layout, office_layout
from splatscan.synthetic.raycast import RayCaster
from splatscan.synthetic.rooms import Room, StoreyInfo
from splatscan.synthetic.structure import Building, FloorPlan
from splatscan.synthetic.trajectory import Frame, TrajectoryConfig, make_trajectory, path_length

PRESETS = ("corridor", "office", "offices", "storeys", "dense-office")
# presets whose layout does not scale with the path: the step stretches so the tour fits
TOUR_PRESETS = ("offices", "storeys", "dense-office")
PRESET_STREAM = {"corridor": 0, "office": 1, "offices": 2, "storeys": 3, "dense-office": 4}


@dataclass(frozen=True)
class SizeSpec:
    name: str
    frames: dict  # preset -> number of timesteps (8 views each)
    image_size: int  # square views
    gaussian_spacing: float  # metres between surface samples
    floater_fraction: float = 0.02


SIZES = {
    "tiny": SizeSpec("tiny", {"corridor": 6, "office": 6, "offices": 24, "storeys": 24, "dense-office": 24}, 96, 0.05),
    "small": SizeSpec("small", {"corridor": 20, "office": 20, "offices": 48, "storeys": 48, "dense-office": 48},
                      192, 0.03),
    "medium": SizeSpec("medium", {"corridor": 100, "office": 100, "offices": 200, "storeys": 160, "dense-office": 160},
                       384, 0.022),
    "full": SizeSpec("full", {"corridor": 279, "office": 817, "offices": 600, "storeys": 480, "dense-office": 480},
                     768, 0.017),
}


@dataclass
class SyntheticScene:
    preset: str
    size: SizeSpec
    seed: int
    classes: list[str]
    objects: list[SceneObject]  # id >= 1, label, parent, prims
    frames: list[Frame]
    cameras: list[Camera]  # 8 per frame, named "<frame>_c<k>"
    plan: FloorPlan | Building
    caster: RayCaster
    extra: dict = field(default_factory=dict)
    storeys: list[StoreyInfo] = field(default_factory=list)  # bottom to top (gt/rooms.json)
    rooms: list[Room] = field(default_factory=list)  # ids 1.., free floor rectangles per room

    def cast_rays(self, origins: np.ndarray, dirs: np.ndarray) -> dict:
        """Nearest surface along each ray. ``origins`` [M, 3] (or [3]), ``dirs`` [M, 3] unit.
        Returns rgb float32 [M, 3] in 0..1 (shaded, textured), t [M] ray distance (inf: miss),
        object_id int [M] (-1: walls/floor/ceiling or miss), prim int [M] (-1: miss)."""
        return self.caster.cast(origins, dirs)

    @property
    def object_labels(self) -> dict[int, str]:
        return {o.id: o.label for o in self.objects}

    @property
    def parents(self) -> dict[int, int]:
        return {o.id: o.parent for o in self.objects if o.parent is not None}


def build_scene(preset: str = "corridor", size: str = "small", seed: int = 0,
                traj: TrajectoryConfig | None = None) -> SyntheticScene:
    traj = traj or TrajectoryConfig()
    if preset not in PRESETS:
        raise InputError(f"preset '{preset}' is not one of {list(PRESETS)}")
    if size not in SIZES:
        raise InputError(f"size '{size}' is not one of {list(SIZES)}")
    spec = SIZES[size]
    n_frames = spec.frames[preset]
    rng = np.random.default_rng([int(seed), PRESET_STREAM[preset]])
    length = traj.step * (n_frames - 1)
    if preset == "corridor":
        layout, classes = corridor_layout(length, rng), CORRIDOR_CLASSES
    elif preset == "office":
        layout, classes = office_layout(length, rng), OFFICE_CLASSES
    elif preset == "offices":
        layout, classes = offices_layout(rng), OFFICE_CLASSES
    elif preset == "dense-office":
        layout, classes = dense_office_layout(rng), OFFICE_CLASSES
    else:
        layout, classes = storeys_layout(rng), OFFICE_CLASSES
    prims, prim_obj, prim_mat, mats = layout.builder.arrays()
    caster = RayCaster(prims, prim_obj, prim_mat, mats, salt=int(seed))
    plan = layout.plan
    if isinstance(plan, Building):
        def is_free(p):
            return plan.is_free(p, 0.2) & (plan.clearance(p) > 0.4)
    else:
        def is_free(p):
            return plan.is_free(p, 0.2) & (plan.clearance(p[:, :2]) > 0.4)
    if preset in TOUR_PRESETS:  # fly the whole tour at least once, whatever the size
        traj = replace(traj, step=max(traj.step, path_length(layout.waypoints) / max(1, n_frames - 1)))
    frames = make_trajectory(layout.waypoints, n_frames, rng, cfg=traj, is_free=is_free)
    f, cx, cy = pinhole_intrinsics(spec.image_size)
    rig = panorama_rotations()
    cams = []
    for fr in frames:
        for v in rig:
            R = v.cam_from_pano @ fr.pano_from_world
            name = view_name(fr.name, v.index)
            cams.append(Camera(name, spec.image_size, spec.image_size, f, f, cx, cy, R, -R @ fr.position,
                               f"{name}.png"))
    rooms = [Room(k + 1, sid, name, tuple(tuple(float(v) for v in r) for r in rects))
             for k, (sid, name, rects) in enumerate(layout.rooms)]
    return SyntheticScene(preset, spec, int(seed), list(classes), layout.builder.objects, frames, cams,
                          layout.plan, caster, storeys=list(layout.storeys), rooms=rooms)
