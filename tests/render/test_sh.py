import numpy as np

from splatscan.render.sh import C0, sh_basis, sh_to_rgb


def test_sh_basis_is_orthonormal_on_the_sphere():
    """Wrong constants or a swapped term break orthonormality: integrate Y_i Y_j over a dense
    Fibonacci sphere (4 pi / n per point)."""
    n = 40000
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = np.pi * (1 + 5 ** 0.5) * k
    d = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    Y = sh_basis(d, 3)  # [n, 16]
    gram = Y.T @ Y * (4 * np.pi / n)
    np.testing.assert_allclose(gram, np.eye(16), atol=2e-3)


def test_inria_signs_and_clamp():
    # degree 1: colour = C0 dc - C1 y sh1 + C1 z sh2 - C1 x sh3 + 0.5, clamped at 0
    sh = np.zeros((1, 4, 3))
    sh[0, 1] = 1.0
    up = sh_to_rgb(sh, np.array([[0.0, 1.0, 0.0]]), np.zeros(3))  # direction +y
    assert np.allclose(up, 0.5 - 0.4886025119029199)
    sh[0, 0] = -10.0
    assert (sh_to_rgb(sh, np.array([[0.0, 1.0, 0.0]]), np.zeros(3)) == 0).all()
    dc = np.zeros((1, 1, 3)) + 1.0
    assert np.allclose(sh_to_rgb(dc, np.ones((1, 3)), np.zeros(3)), C0 + 0.5)
