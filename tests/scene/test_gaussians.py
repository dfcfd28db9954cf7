import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from splatscan.errors import FormatError
from splatscan.scene import SH_C0, GaussianScene, read_ply, write_ply
from splatscan.scene.gaussians import inria_property_names


def random_scene(n=50, degree=3, seed=0, extra=False):
    rng = np.random.default_rng(seed)
    k = (degree + 1) ** 2
    scene = GaussianScene(
        means=rng.normal(size=(n, 3)),
        quats=rng.normal(size=(n, 4)),
        log_scales=rng.normal(-3, 0.5, size=(n, 3)),
        opacity_logits=rng.normal(size=n),
        sh=rng.normal(size=(n, k, 3)),
    )
    if extra:
        scene.extra["obj_dc_0"] = rng.normal(size=n).astype(np.float32)
    return scene


def exporter_rows(scene, normals=True):
    """Rows laid out the way INRIA's save_ply (normals=True) or gsplat's export_splats
    (normals=False) lay them out: f_rest channel-major, transposed from [N, K, 3]."""
    n, k = len(scene), scene.sh.shape[1]
    names = inria_property_names(scene.sh_degree, normals=normals)
    cols = [scene.means]
    if normals:
        cols.append(np.zeros((n, 3), np.float32))
    cols += [scene.sh[:, 0], scene.sh[:, 1:].transpose(0, 2, 1).reshape(n, 3 * (k - 1)),
             scene.opacity_logits[:, None], scene.log_scales, scene.quats]
    flat = np.concatenate(cols, axis=1).astype(np.float32)
    rows = np.empty(n, dtype=[(nm, "f4") for nm in names])
    for i, nm in enumerate(names):
        rows[nm] = flat[:, i]
    return rows


@pytest.mark.parametrize("degree", [0, 1, 2, 3])
def test_round_trip_keeps_everything(tmp_path, degree):
    scene = random_scene(degree=degree, extra=True)
    write_ply(scene, tmp_path / "g.ply")
    back = read_ply(tmp_path / "g.ply")
    for name in ("means", "quats", "log_scales", "opacity_logits", "sh"):
        np.testing.assert_array_equal(getattr(back, name), getattr(scene, name))
    np.testing.assert_array_equal(back.extra["obj_dc_0"], scene.extra["obj_dc_0"])
    ply = PlyData.read(str(tmp_path / "g.ply"))
    assert [p.name for p in ply["vertex"].properties] == inria_property_names(degree) + ["obj_dc_0"]
    assert ply.byte_order == "<" and not ply.text


@pytest.mark.parametrize("degree", [0, 3])
@pytest.mark.parametrize("normals", [True, False], ids=["inria", "gsplat"])
def test_reads_exporter_layouts(tmp_path, degree, normals):
    scene = random_scene(degree=degree)
    PlyData([PlyElement.describe(exporter_rows(scene, normals), "vertex")], byte_order="<").write(
        str(tmp_path / "x.ply"))
    back = read_ply(tmp_path / "x.ply")
    np.testing.assert_array_equal(back.sh, scene.sh)
    np.testing.assert_array_equal(back.means, scene.means)
    # channel-major f_rest: f_rest_{c*15 + (k-1)} is coefficient k of channel c
    if degree == 3:
        raw = PlyData.read(str(tmp_path / "x.ply"))["vertex"]
        assert raw["f_rest_16"][0] == pytest.approx(scene.sh[0, 2, 1])


def test_activations():
    scene = GaussianScene.from_activated(np.zeros((2, 3)), np.full((2, 3), 0.1), [[2, 0, 0, 0]] * 2,
                                         [0.25, 0.9], [[0.5, 0.5, 0.5], [1, 0, 0]])
    np.testing.assert_allclose(scene.opacities, [0.25, 0.9], rtol=1e-5)
    np.testing.assert_allclose(scene.scales, 0.1, rtol=1e-6)
    np.testing.assert_allclose(scene.rotations[0], [1, 0, 0, 0])
    np.testing.assert_allclose(scene.base_colors[1], [1, 0, 0], atol=1e-6)
    assert scene.sh[1, 0, 0] == pytest.approx(0.5 / SH_C0)


def test_concatenated_keeps_order_and_pads_extras():
    a = GaussianScene.from_activated(np.zeros((2, 3)), np.full((2, 3), 0.1), [[1, 0, 0, 0]] * 2, [0.5, 0.6],
                                     [[0.5, 0.5, 0.5]] * 2)
    a.extra["obj_dc_0"] = np.array([3.0, 4.0], np.float32)
    b = GaussianScene.from_activated(np.ones((1, 3)), np.full((1, 3), 0.2), [[1, 0, 0, 0]], [0.9], [[1, 0, 0]])
    c = a.concatenated(b)
    assert len(c) == 3 and np.allclose(c.means[2], 1.0)
    np.testing.assert_allclose(c.opacities, [0.5, 0.6, 0.9], rtol=1e-5)
    assert c.extra["obj_dc_0"].tolist() == [3.0, 4.0, 0.0] and c.extra["obj_dc_0"].dtype == np.float32
    deg1 = GaussianScene(np.zeros((1, 3)), [[1, 0, 0, 0]], np.zeros((1, 3)), [0.0], np.zeros((1, 4, 3)))
    with pytest.raises(ValueError, match="SH degree"):
        a.concatenated(deg1)


def test_refuses_truncated(tmp_path):
    write_ply(random_scene(200), tmp_path / "g.ply")
    data = (tmp_path / "g.ply").read_bytes()
    (tmp_path / "t.ply").write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match="t.ply.*truncated"):
        read_ply(tmp_path / "t.ply")


def test_refuses_wrong_property_order(tmp_path):
    rows = exporter_rows(random_scene(degree=0))
    names = list(rows.dtype.names)
    names[-1], names[-2] = names[-2], names[-1]  # rot_3 before rot_2
    swapped = np.empty(len(rows), dtype=[(n, "f4") for n in names])
    for n in names:
        swapped[n] = rows[n]
    PlyData([PlyElement.describe(swapped, "vertex")], byte_order="<").write(str(tmp_path / "w.ply"))
    with pytest.raises(FormatError, match="field 'rot_2'"):
        read_ply(tmp_path / "w.ply")


def test_refuses_nan_positions(tmp_path):
    scene = random_scene()
    scene.means[7, 1] = np.nan
    write_ply(scene, tmp_path / "n.ply")
    with pytest.raises(FormatError, match="x/y/z.*row 7"):
        read_ply(tmp_path / "n.ply")


def test_refuses_big_endian_and_ascii(tmp_path):
    rows = exporter_rows(random_scene(degree=0))
    PlyData([PlyElement.describe(rows, "vertex")], byte_order=">").write(str(tmp_path / "b.ply"))
    with pytest.raises(FormatError, match="big-endian"):
        read_ply(tmp_path / "b.ply")
    PlyData([PlyElement.describe(rows, "vertex")], text=True).write(str(tmp_path / "a.ply"))
    with pytest.raises(FormatError, match="ASCII"):
        read_ply(tmp_path / "a.ply")


def test_refuses_double_properties_and_odd_sh(tmp_path):
    rows = exporter_rows(random_scene(degree=0))
    dbl = rows.astype([(n, "f8") for n in rows.dtype.names])
    PlyData([PlyElement.describe(dbl, "vertex")], byte_order="<").write(str(tmp_path / "d.ply"))
    with pytest.raises(FormatError, match="float32"):
        read_ply(tmp_path / "d.ply")
    odd = np.empty(3, dtype=[(n, "f4") for n in inria_property_names(0)[:9] + ["f_rest_0"] +
                              inria_property_names(0)[9:]])
    PlyData([PlyElement.describe(odd, "vertex")], byte_order="<").write(str(tmp_path / "o.ply"))
    with pytest.raises(FormatError, match="f_rest"):
        read_ply(tmp_path / "o.ply")


def test_missing_file_names_it(tmp_path):
    with pytest.raises(FormatError, match="nope.ply: file not found"):
        read_ply(tmp_path / "nope.ply")
