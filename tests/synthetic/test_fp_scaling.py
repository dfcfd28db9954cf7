"""The simulated detector's false-positive rate grows with the class list (paper §3.3)."""

import numpy as np

from splatscan.synthetic.detector_noise import FP_REFERENCE_CLASSES, NOISE_LEVELS, noisy_masks, view_rng


def _fp_per_view(classes, n_views=400):
    depth = np.full((32, 32), 3.0, np.float32)
    fp = 0
    for i in range(n_views):
        r = noisy_masks(f"v{i}", [], depth, classes, NOISE_LEVELS["paper"], view_rng(0, f"v{i}", "paper"))
        fp += r.n_false_positive
    return fp / n_views


def test_false_positives_scale_with_the_number_of_classes():
    few = [f"c{i}" for i in range(8)]
    many = [f"c{i}" for i in range(FP_REFERENCE_CLASSES)]
    rate_few, rate_many = _fp_per_view(few), _fp_per_view(many)
    expected_many = NOISE_LEVELS["paper"].fp_per_view
    # Poisson means over 400 views: within a few standard errors
    assert abs(rate_many - expected_many) < 4 * np.sqrt(expected_many / 400)
    assert abs(rate_few - expected_many * 8 / FP_REFERENCE_CLASSES) < 4 * np.sqrt(expected_many * 8 / 29 / 400)
    assert rate_few < rate_many
