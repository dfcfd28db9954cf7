"""Indoor assets built from boxes and vertical cylinders at realistic sizes (metres).

Each builder authors its object in the local wall frame of ``Placement`` (x along the wall,
y into the room, z up; the wall face is y = 0) and returns the objects it made. ``Style``
holds a scene's choice of colours so that repeated instances are identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatscan.synthetic.builder import Material, Placement, SceneBuilder, SceneObject

M = Material
BLACK = M((0.06, 0.06, 0.07), 0.1, 8.0)
DARK = M((0.15, 0.15, 0.17), 0.15, 6.0)
STEEL = M((0.62, 0.63, 0.65), 0.12, 10.0, 2)
RED = M((0.78, 0.08, 0.07), 0.1, 6.0)
WHITE = M((0.92, 0.92, 0.9), 0.05, 5.0)
GLASS = M((0.62, 0.78, 0.92), 0.25, 1.5, 0, True)  # daylight through the pane
SCREEN = M((0.1, 0.14, 0.22), 0.35, 3.0, 0, True)
LAMP = M((1.0, 0.98, 0.92), 0.03, 2.0, 0, True)
EXIT = M((0.1, 0.75, 0.25), 0.15, 12.0, 0, True)


@dataclass(frozen=True)
class Style:
    door: Material
    frame: Material
    desk: Material
    chair: Material
    cabinet: Material
    cupboard: Material
    accent: Material

    @classmethod
    def sample(cls, rng: np.random.Generator) -> Style:
        woods = [(0.55, 0.36, 0.2), (0.68, 0.5, 0.32), (0.42, 0.27, 0.16), (0.75, 0.62, 0.45)]
        paints = [(0.35, 0.42, 0.55), (0.5, 0.5, 0.5), (0.72, 0.7, 0.62), (0.3, 0.45, 0.38)]
        greys = [(0.3, 0.3, 0.32), (0.55, 0.56, 0.58), (0.2, 0.22, 0.3)]

        def pick(opts, amp, freq, pat):
            c = np.asarray(opts[rng.integers(len(opts))]) * rng.uniform(0.9, 1.1)
            return M(tuple(np.clip(c, 0, 1).round(3).tolist()), amp, freq, pat)

        return cls(door=pick(woods + paints, 0.25, 3.0, 1), frame=pick(greys, 0.1, 6.0, 0),
                   desk=pick(woods + [(0.85, 0.85, 0.82)], 0.2, 2.5, 1), chair=pick(greys + paints, 0.2, 9.0, 0),
                   cabinet=pick(greys + [(0.8, 0.8, 0.78)], 0.12, 4.0, 2), cupboard=pick(woods + paints, 0.2, 3.0, 2),
                   accent=pick(paints, 0.3, 5.0, 0))


def door(b: SceneBuilder, at: Placement, st: Style, *, width: float = 0.9, pane: bool = False) -> list[SceneObject]:
    """A door panel 2.1 m high proud of the wall; with ``pane`` a window in the door (own object)."""
    d = b.new_object("door")
    b.box((0, 0, 0), (width, 0.035, 2.1), st.door, d, at)
    b.box((width - 0.14, 0.035, 0.95), (width - 0.06, 0.075, 1.0), STEEL, d, at)  # handle
    out = [d]
    if pane:
        w = b.new_object("window", parent=d.id)
        b.box((width * 0.3, 0.035, 1.25), (width * 0.7, 0.05, 1.9), GLASS, w, at)
        out.append(w)
    return out


def window(b: SceneBuilder, at: Placement, st: Style, *, width: float, height: float, sill: float) -> list[SceneObject]:
    w = b.new_object("window")
    f = 0.05
    b.box((0, 0, sill), (width, 0.04, sill + f), st.frame, w, at)
    b.box((0, 0, sill + height - f), (width, 0.04, sill + height), st.frame, w, at)
    b.box((0, 0, sill + f), (f, 0.04, sill + height - f), st.frame, w, at)
    b.box((width - f, 0, sill + f), (width, 0.04, sill + height - f), st.frame, w, at)
    b.box((f, 0, sill + f), (width - f, 0.015, sill + height - f), GLASS, w, at)
    return [w]


def exit_sign(b: SceneBuilder, at: Placement, ceiling: float) -> list[SceneObject]:
    """Hung from the ceiling, facing along the local y axis."""
    o = b.new_object("exit sign")
    b.box((-0.16, -0.025, ceiling - 0.3), (0.16, 0.025, ceiling - 0.14), EXIT, o, at)
    b.box((-0.01, -0.01, ceiling - 0.14), (0.01, 0.01, ceiling), STEEL, o, at)
    return [o]


def wall_exit_sign(b: SceneBuilder, at: Placement, z: float) -> list[SceneObject]:
    o = b.new_object("exit sign")
    b.box((0, 0, z), (0.32, 0.05, z + 0.16), EXIT, o, at)
    return [o]


def fire_alarm(b: SceneBuilder, at: Placement) -> list[SceneObject]:
    o = b.new_object("fire alarm")
    b.box((0, 0, 1.2), (0.09, 0.04, 1.33), RED, o, at)
    b.box((0.025, 0.04, 1.25), (0.065, 0.05, 1.28), WHITE, o, at)
    return [o]


def fire_extinguisher(b: SceneBuilder, at: Placement) -> list[SceneObject]:
    o = b.new_object("fire extinguisher")
    r = 0.08
    b.cylinder((r, r), r, 0.35, 0.82, RED, o, at)
    b.box((r - 0.02, r - 0.02, 0.82), (r + 0.02, r + 0.02, 0.9), BLACK, o, at)
    b.box((r - 0.06, 0.0, 0.86), (r + 0.06, 0.02, 0.9), BLACK, o, at)  # hose bracket on the wall
    return [o]


def drinking_fountain(b: SceneBuilder, at: Placement) -> list[SceneObject]:
    o = b.new_object("drinking fountain")
    b.box((0, 0, 0.5), (0.46, 0.04, 1.05), STEEL, o, at)  # back plate
    b.box((0.02, 0.04, 0.78), (0.44, 0.4, 0.98), STEEL, o, at)  # basin
    b.box((0.18, 0.1, 0.98), (0.26, 0.18, 1.03), DARK, o, at)  # spout
    return [o]


def television(b: SceneBuilder, at: Placement, *, width: float = 1.0, z: float = 1.5) -> list[SceneObject]:
    o = b.new_object("television")
    h = width * 0.57
    b.box((0, 0, z), (width, 0.05, z + h), BLACK, o, at)
    b.box((0.03, 0.05, z + 0.03), (width - 0.03, 0.06, z + h - 0.03), SCREEN, o, at)
    return [o]


def ceiling_lamp(b: SceneBuilder, at: Placement, ceiling: float, *, size=(0.6, 1.2)) -> list[SceneObject]:
    o = b.new_object("lamp")
    sx, sy = size
    b.box((-sx / 2 - 0.03, -sy / 2 - 0.03, ceiling - 0.05), (sx / 2 + 0.03, sy / 2 + 0.03, ceiling), WHITE, o, at)
    b.box((-sx / 2, -sy / 2, ceiling - 0.06), (sx / 2, sy / 2, ceiling - 0.05), LAMP, o, at)
    return [o]


def floor_lamp(b: SceneBuilder, at: Placement) -> list[SceneObject]:
    o = b.new_object("lamp")
    b.cylinder((0, 0), 0.15, 0.0, 0.03, DARK, o, at)
    b.cylinder((0, 0), 0.015, 0.03, 1.5, STEEL, o, at)
    b.cylinder((0, 0), 0.2, 1.5, 1.75, WHITE, o, at)
    return [o]


def poster(b: SceneBuilder, at: Placement, rng: np.random.Generator) -> list[SceneObject]:
    o = b.new_object("poster")
    w, h = rng.uniform(0.45, 0.8), rng.uniform(0.6, 1.0)
    z = rng.uniform(1.1, 1.4)
    colour = tuple(np.clip(rng.uniform(0.2, 0.95, 3), 0, 1).round(3).tolist())
    b.box((0, 0, z), (w, 0.008, z + h), M(colour, 0.6, rng.uniform(3, 9), 0), o, at)
    return [o]


def whiteboard(b: SceneBuilder, at: Placement, st: Style, *, width: float) -> list[SceneObject]:
    o = b.new_object("whiteboard")
    b.box((0, 0, 0.9), (width, 0.02, 2.1), WHITE, o, at)
    b.box((0, 0.0, 0.86), (width, 0.07, 0.9), st.frame, o, at)  # pen tray
    return [o]


def cupboard(b: SceneBuilder, at: Placement, st: Style, *, width: float, height: float = 1.9,
             depth: float = 0.45, z0: float = 0.0) -> list[SceneObject]:
    o = b.new_object("cupboard")
    b.box((0, 0, z0), (width, depth, z0 + height), st.cupboard, o, at)
    n = max(1, int(round(width / 0.45)))
    for k in range(n):
        x = (k + 0.5) * width / n + (0.04 if k % 2 == 0 else -0.06)
        b.box((x, depth, z0 + height * 0.45), (x + 0.02, depth + 0.02, z0 + height * 0.45 + 0.12), STEEL, o, at)
    return [o]


def file_cabinet(b: SceneBuilder, at: Placement, st: Style, *, drawers: int = 3) -> list[SceneObject]:
    o = b.new_object("file cabinet")
    h = 0.36 * drawers
    b.box((0, 0, 0), (0.42, 0.6, h), st.cabinet, o, at)
    for k in range(drawers):
        z = 0.36 * k + 0.25
        b.box((0.15, 0.6, z), (0.27, 0.62, z + 0.03), STEEL, o, at)
    return [o]


def trash_can(b: SceneBuilder, at: Placement, xy=(0.2, 0.2)) -> list[SceneObject]:
    o = b.new_object("trash can")
    b.cylinder(xy, 0.16, 0.0, 0.42, DARK, o, at)
    return [o]


def ladder(b: SceneBuilder, at: Placement) -> list[SceneObject]:
    o = b.new_object("ladder")
    m = M((0.85, 0.7, 0.15), 0.1, 8.0)
    for x in (0.0, 0.44):
        b.box((x, 0.02, 0), (x + 0.05, 0.09, 1.85), m, o, at)
    for k in range(6):
        z = 0.28 + k * 0.28
        b.box((0.05, 0.04, z), (0.44, 0.07, z + 0.03), m, o, at)
    return [o]


def bench(b: SceneBuilder, at: Placement, st: Style, *, width: float = 1.5) -> list[SceneObject]:
    o = b.new_object("bench")
    b.box((0, 0.05, 0.42), (width, 0.45, 0.47), st.desk, o, at)
    for x in (0.05, width - 0.1):
        b.box((x, 0.1, 0), (x + 0.05, 0.4, 0.42), DARK, o, at)
    return [o]


def chair(b: SceneBuilder, at: Placement, st: Style) -> list[SceneObject]:
    """Office chair centred on the local origin, its back towards -y."""
    o = b.new_object("chair")
    b.cylinder((0, 0), 0.3, 0.02, 0.06, DARK, o, at)
    b.cylinder((0, 0), 0.03, 0.06, 0.42, STEEL, o, at)
    b.box((-0.24, -0.24, 0.42), (0.24, 0.22, 0.5), st.chair, o, at)
    b.box((-0.22, -0.28, 0.55), (0.22, -0.23, 1.0), st.chair, o, at)
    b.box((-0.03, -0.27, 0.5), (0.03, -0.24, 0.55), STEEL, o, at)
    return [o]


def table(b: SceneBuilder, at: Placement, st: Style, *, w: float, d: float, label: str = "table",
          h: float = 0.74) -> tuple[list[SceneObject], float]:
    """A table (or desk) with its front edge on local y = 0; returns its objects and top height."""
    o = b.new_object(label)
    b.box((0, 0, h - 0.03), (w, d, h), st.desk, o, at)
    if label == "desk":
        b.box((0, 0.05, 0), (0.03, d - 0.05, h - 0.03), st.desk, o, at)
        b.box((w - 0.03, 0.05, 0), (w, d - 0.05, h - 0.03), st.desk, o, at)
        b.box((0.03, d - 0.08, 0.3), (w - 0.03, d - 0.05, h - 0.03), st.desk, o, at)
    else:
        for x in (0.04, w - 0.08):
            for y in (0.04, d - 0.08):
                b.box((x, y, 0), (x + 0.04, y + 0.04, h - 0.03), STEEL, o, at)
    return [o], h


def monitor(b: SceneBuilder, at: Placement, x: float, y: float, z: float, *, width: float = 0.56) -> list[SceneObject]:
    """Monitor standing on a surface at height z, screen facing -y, centred at local (x, y)."""
    o = b.new_object("computer monitor")
    b.box((x - 0.1, y - 0.08, z), (x + 0.1, y + 0.08, z + 0.015), DARK, o, at)
    b.box((x - 0.02, y + 0.02, z + 0.015), (x + 0.02, y + 0.05, z + 0.12), DARK, o, at)
    h = width * 0.6
    b.box((x - width / 2, y - 0.01, z + 0.12), (x + width / 2, y + 0.02, z + 0.12 + h), BLACK, o, at)
    b.box((x - width / 2 + 0.015, y - 0.015, z + 0.135), (x + width / 2 - 0.015, y - 0.01, z + 0.105 + h),
          SCREEN, o, at)
    return [o]


def keyboard(b: SceneBuilder, at: Placement, x: float, y: float, z: float) -> list[SceneObject]:
    o = b.new_object("computer keyboard")
    b.box((x - 0.22, y - 0.07, z), (x + 0.22, y + 0.07, z + 0.025), M((0.2, 0.2, 0.22), 0.5, 40.0, 3), o, at)
    return [o]


def mouse(b: SceneBuilder, at: Placement, x: float, y: float, z: float) -> list[SceneObject]:
    o = b.new_object("computer mouse")
    b.box((x - 0.03, y - 0.055, z), (x + 0.03, y + 0.055, z + 0.035), DARK, o, at)
    return [o]


def laptop(b: SceneBuilder, at: Placement, x: float, y: float, z: float) -> list[SceneObject]:
    o = b.new_object("laptop")
    b.box((x - 0.17, y - 0.12, z), (x + 0.17, y + 0.12, z + 0.02), STEEL, o, at)
    b.box((x - 0.17, y + 0.12, z), (x + 0.17, y + 0.135, z + 0.23), STEEL, o, at)
    b.box((x - 0.15, y + 0.115, z + 0.03), (x + 0.15, y + 0.12, z + 0.21), SCREEN, o, at)
    return [o]


def mug(b: SceneBuilder, at: Placement, x: float, y: float, z: float, rng) -> list[SceneObject]:
    o = b.new_object("mug")
    colour = tuple(np.clip(rng.uniform(0.1, 0.95, 3), 0, 1).round(3).tolist())
    b.cylinder((x, y), 0.042, z, z + 0.1, M(colour, 0.1, 10.0), o, at)
    b.box((x + 0.042, y - 0.008, z + 0.03), (x + 0.07, y + 0.008, z + 0.08), M(colour, 0.1, 10.0), o, at)
    return [o]


def bottle(b: SceneBuilder, at: Placement, x: float, y: float, z: float, rng) -> list[SceneObject]:
    o = b.new_object("bottle")
    colour = [(0.3, 0.55, 0.85), (0.2, 0.6, 0.3), (0.85, 0.85, 0.9)][rng.integers(3)]
    b.cylinder((x, y), 0.035, z, z + 0.18, M(colour, 0.2, 6.0, 2), o, at)
    b.cylinder((x, y), 0.015, z + 0.18, z + 0.23, WHITE, o, at)
    return [o]


def headphones(b: SceneBuilder, at: Placement, x: float, y: float, z: float) -> list[SceneObject]:
    o = b.new_object("headphones")
    b.cylinder((x - 0.08, y), 0.045, z, z + 0.04, BLACK, o, at)
    b.cylinder((x + 0.08, y), 0.045, z, z + 0.04, BLACK, o, at)
    b.box((x - 0.08, y - 0.015, z + 0.04), (x + 0.08, y + 0.015, z + 0.06), DARK, o, at)
    return [o]


def telephone(b: SceneBuilder, at: Placement, x: float, y: float, z: float) -> list[SceneObject]:
    o = b.new_object("telephone")
    b.box((x - 0.1, y - 0.09, z), (x + 0.1, y + 0.09, z + 0.06), M((0.25, 0.25, 0.27), 0.3, 25.0, 3), o, at)
    b.box((x - 0.1, y - 0.09, z + 0.06), (x - 0.05, y + 0.09, z + 0.1), DARK, o, at)
    return [o]


def printer(b: SceneBuilder, at: Placement, x: float, y: float, z: float) -> list[SceneObject]:
    o = b.new_object("printer")
    b.box((x - 0.25, y - 0.22, z), (x + 0.25, y + 0.22, z + 0.38), M((0.82, 0.82, 0.8), 0.08, 6.0, 2), o, at)
    b.box((x - 0.18, y - 0.28, z + 0.1), (x + 0.18, y - 0.22, z + 0.14), DARK, o, at)
    return [o]


def refrigerator(b: SceneBuilder, at: Placement) -> list[SceneObject]:
    o = b.new_object("refrigerator")
    b.box((0, 0, 0), (0.72, 0.7, 1.8), M((0.86, 0.86, 0.84), 0.05, 4.0), o, at)
    b.box((0.62, 0.7, 0.9), (0.65, 0.74, 1.5), STEEL, o, at)
    return [o]


def microwave(b: SceneBuilder, at: Placement, x: float, z: float) -> list[SceneObject]:
    o = b.new_object("microwave")
    b.box((x, 0.1, z), (x + 0.5, 0.48, z + 0.3), STEEL, o, at)
    b.box((x + 0.04, 0.48, z + 0.04), (x + 0.34, 0.49, z + 0.26), BLACK, o, at)
    return [o]


def oven(b: SceneBuilder, at: Placement, x: float) -> list[SceneObject]:
    o = b.new_object("oven")
    b.box((x, 0, 0), (x + 0.6, 0.6, 0.88), M((0.2, 0.2, 0.22), 0.1, 6.0, 2), o, at)
    b.box((x + 0.06, 0.6, 0.15), (x + 0.54, 0.615, 0.6), BLACK, o, at)
    b.box((x + 0.08, 0.6, 0.68), (x + 0.52, 0.63, 0.7), STEEL, o, at)
    return [o]


def sink(b: SceneBuilder, at: Placement, x: float, z: float) -> list[SceneObject]:
    o = b.new_object("sink")
    b.box((x, 0.12, z), (x + 0.6, 0.5, z + 0.02), STEEL, o, at)
    b.box((x + 0.27, 0.03, z), (x + 0.33, 0.08, z + 0.3), STEEL, o, at)
    b.box((x + 0.28, 0.08, z + 0.25), (x + 0.32, 0.25, z + 0.29), STEEL, o, at)
    return [o]
