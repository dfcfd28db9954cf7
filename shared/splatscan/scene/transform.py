"""A similarity transform of a reconstruction (another SfM run's arbitrary frame and scale):
the Gaussians and the cameras move together, so every image sees the same scene."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from splatscan.scene.cameras import Camera
from splatscan.scene.gaussians import GaussianScene


def transform_gaussians(g: GaussianScene, scale: float, R: npt.NDArray[np.float64],
                        t: npt.NDArray[np.float64]) -> GaussianScene:
    """x' = scale·R·x + t; orientations rotated by R, sizes scaled (colour and SH unchanged:
    the rotation of higher SH bands is left out, so view-dependent colour is only exact at degree 0)."""
    rot = Rotation.from_matrix(R) * Rotation.from_quat(g.rotations[:, [1, 2, 3, 0]])
    q = rot.as_quat()[:, [3, 0, 1, 2]]
    return GaussianScene(g.means.astype(np.float64) @ (scale * R).T + t, q, g.log_scales + np.log(scale),
                         g.opacity_logits, g.sh, dict(g.extra))


def transform_camera(c: Camera, scale: float, R: npt.NDArray[np.float64], t: npt.NDArray[np.float64]) -> Camera:
    """The same view of the transformed world: x_cam' = scale·x_cam."""
    R_new = np.asarray(c.R) @ R.T
    return dataclasses.replace(c, R=R_new, t=scale * np.asarray(c.t) - R_new @ t)
