import numpy as np
import pytest

from tests.render.reference import random_scene, rotated_camera

ALL = ("rgb", "alpha", "median_depth", "expected_depth", "median_index")


@pytest.fixture(scope="session")
def random_cases():
    """(scene, camera) pairs: dense and sparse random scenes seen from rotated, shifted cameras."""
    cases = []
    for seed, n in [(0, 60), (1, 150), (2, 400), (3, 25)]:
        scene, cam = random_scene(n, seed)
        cases.append((scene, rotated_camera(cam, seed + 100)))
    return cases


def compare(ref: dict, out: dict, atol: float = 1e-4, max_bad: float = 0.002) -> None:
    """The stated tolerance: every float output within ``atol`` of the float64 reference and the
    median index identical, on all but ``max_bad`` of the pixels (a float32 backend may flip a
    threshold -- 1/255, T < 1e-4, T = 0.5 -- on a handful of pixels)."""
    n = ref["alpha"].size
    for key in out:
        a, b = np.asarray(ref[key]), np.asarray(out[key])
        assert a.shape == b.shape, key
        if key == "median_index":
            bad = a != b
        else:
            bad = (np.isnan(a) != np.isnan(b)) | (np.abs(np.nan_to_num(a) - np.nan_to_num(b)) > atol)
            if bad.ndim == 3:
                bad = bad.any(-1)
        assert bad.sum() <= max_bad * n, f"{key}: {bad.sum()} of {n} pixels differ from the reference"
