"""GaussianScene and the INRIA 3DGS PLY layout (docs/formats.md "gaussians.ply")."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError

SH_C0 = 0.28209479177387814
_BASE_HEAD = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"]
# Stored parameters are float32 after __post_init__; the constructor takes any float array.
FloatArray = npt.NDArray[np.floating[Any]]
_BASE_TAIL = ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]


def inria_property_names(sh_degree: int, normals: bool = True) -> list[str]:
    """The exact INRIA property order for SH degree ``sh_degree``. gsplat's exporter writes
    the same order without ``nx ny nz`` (``normals=False``); both are read, INRIA's is written."""
    n_rest = 3 * ((sh_degree + 1) ** 2 - 1)
    head = _BASE_HEAD if normals else [p for p in _BASE_HEAD if p not in ("nx", "ny", "nz")]
    return head + [f"f_rest_{i}" for i in range(n_rest)] + _BASE_TAIL


@dataclass
class GaussianScene:
    """A 3DGS scene with stored (pre-activation) parameters, as in the INRIA PLY.

    A Gaussian's index is its row; every other file refers to Gaussians by it.
    """

    means: FloatArray  # [N, 3] float32, world frame, metres
    quats: FloatArray  # [N, 4] float32, w x y z, unnormalised as stored
    log_scales: FloatArray  # [N, 3] float32, s = exp(log_scales)
    opacity_logits: FloatArray  # [N] float32, alpha = sigmoid(opacity_logits)
    sh: FloatArray  # [N, K, 3] float32, K = (D+1)^2; sh[:, 0] is f_dc
    extra: dict[str, npt.NDArray[Any]] = field(default_factory=dict)  # other PLY properties, [N] each

    def __post_init__(self) -> None:
        n = self.means.shape[0]
        self.means = np.ascontiguousarray(self.means, dtype=np.float32).reshape(n, 3)
        self.quats = np.ascontiguousarray(self.quats, dtype=np.float32).reshape(n, 4)
        self.log_scales = np.ascontiguousarray(self.log_scales, dtype=np.float32).reshape(n, 3)
        self.opacity_logits = np.ascontiguousarray(self.opacity_logits, dtype=np.float32).reshape(n)
        sh = np.ascontiguousarray(self.sh, dtype=np.float32)
        if sh.ndim == 2:
            sh = sh.reshape(n, 1, 3)
        k = sh.shape[1]
        if sh.shape != (n, k, 3) or k not in (1, 4, 9, 16):
            raise ValueError(f"sh must be [N, (D+1)^2, 3] with D in 0..3, got {sh.shape}")
        self.sh = sh

    def __len__(self) -> int:
        return int(self.means.shape[0])

    @property
    def sh_degree(self) -> int:
        return int(round(np.sqrt(self.sh.shape[1]))) - 1

    @property
    def opacities(self) -> npt.NDArray[np.float32]:  # [N]
        return np.asarray(1.0 / (1.0 + np.exp(-self.opacity_logits)), np.float32)

    @property
    def scales(self) -> npt.NDArray[np.float32]:  # [N, 3]
        return np.exp(self.log_scales, dtype=np.float32)

    @property
    def rotations(self) -> npt.NDArray[np.float32]:  # [N, 4] normalised wxyz
        norm = np.linalg.norm(self.quats, axis=1, keepdims=True)
        return np.asarray(self.quats / np.maximum(norm, 1e-12), np.float32)

    @property
    def base_colors(self) -> npt.NDArray[np.float32]:  # [N, 3] view-independent colour in [0, 1]
        return np.asarray(np.clip(SH_C0 * self.sh[:, 0] + 0.5, 0.0, 1.0), np.float32)

    def subset(self, index: npt.NDArray[np.integer[Any]] | npt.NDArray[np.bool_]) -> GaussianScene:
        """The Gaussians at ``index`` (int rows or a boolean mask), extras kept."""
        return GaussianScene(self.means[index], self.quats[index], self.log_scales[index],
                             self.opacity_logits[index], self.sh[index],
                             {k: v[index] for k, v in self.extra.items()})

    def concatenated(self, other: GaussianScene) -> GaussianScene:
        """These Gaussians followed by ``other``'s (same SH degree); an extra property only one
        side has is 0 for the other side's rows."""
        if other.sh.shape[1] != self.sh.shape[1]:
            raise ValueError(f"SH degree {other.sh_degree} cannot follow degree {self.sh_degree}")
        extra: dict[str, npt.NDArray[Any]] = {}
        for k in list(self.extra) + [k for k in other.extra if k not in self.extra]:
            dtype = (self.extra[k] if k in self.extra else other.extra[k]).dtype
            extra[k] = np.concatenate([self.extra.get(k, np.zeros(len(self), dtype)),
                                       other.extra.get(k, np.zeros(len(other), dtype))])
        return GaussianScene(np.concatenate([self.means, other.means]), np.concatenate([self.quats, other.quats]),
                             np.concatenate([self.log_scales, other.log_scales]),
                             np.concatenate([self.opacity_logits, other.opacity_logits]),
                             np.concatenate([self.sh, other.sh]), extra)

    @classmethod
    def from_activated(cls, means: npt.ArrayLike, scales: npt.ArrayLike, rotations: npt.ArrayLike,
                       opacities: npt.ArrayLike, colors: npt.ArrayLike, sh_degree: int = 0) -> GaussianScene:
        """Build from activated values: scales [N,3] > 0, opacities [N] in (0,1), colors [N,3]."""
        opac = np.clip(np.asarray(opacities, np.float64), 1e-6, 1 - 1e-6)
        n = len(opac)
        sh = np.zeros((n, (sh_degree + 1) ** 2, 3), np.float32)
        sh[:, 0] = (np.asarray(colors, np.float32) - 0.5) / SH_C0
        return cls(np.asarray(means), np.asarray(rotations), np.log(np.asarray(scales)),
                   np.log(opac / (1 - opac)), sh)


def write_ply(scene: GaussianScene, path: str | Path) -> None:
    """Write ``scene`` in the INRIA layout: binary little-endian, float32, exact order."""
    from plyfile import PlyData, PlyElement

    n = len(scene)
    d = scene.sh_degree
    names = inria_property_names(d)
    extra_names = [k for k in scene.extra if k not in names]
    dtype = [(name, "<f4") for name in names] + [(k, scene.extra[k].dtype.newbyteorder("<").str)
                                                   for k in extra_names]
    rows = np.empty(n, dtype=dtype)
    rows["x"], rows["y"], rows["z"] = scene.means.T
    for normal in ("nx", "ny", "nz"):
        rows[normal] = 0.0
    for c in range(3):
        rows[f"f_dc_{c}"] = scene.sh[:, 0, c]
    k_rest = scene.sh.shape[1] - 1
    # channel-major: f_rest_{c*k_rest + (k-1)} = coefficient k of channel c
    rest = scene.sh[:, 1:, :].transpose(0, 2, 1).reshape(n, 3 * k_rest)
    for i in range(3 * k_rest):
        rows[f"f_rest_{i}"] = rest[:, i]
    rows["opacity"] = scene.opacity_logits
    for i in range(3):
        rows[f"scale_{i}"] = scene.log_scales[:, i]
    for i in range(4):
        rows[f"rot_{i}"] = scene.quats[:, i]
    for k in extra_names:
        rows[k] = scene.extra[k]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    PlyData([PlyElement.describe(rows, "vertex")], text=False, byte_order="<").write(str(tmp))
    tmp.replace(path)


def open_ply(path: Path, mmap: bool = False) -> tuple[Any, int, list[str], list[str]]:
    """The vertex element of an INRIA-layout PLY after the header checks of docs/formats.md:
    (vertex, SH degree, INRIA property names, every property name)."""
    from plyfile import PlyData

    path = Path(path)
    if not path.is_file():
        raise FormatError(path, "file not found", hint="a scan needs gaussians.ply "
                          "(train one with 'splatscan reconstruct' or bring one with 'splatscan import')")
    try:
        ply = PlyData.read(str(path), mmap="r") if mmap else PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for truncated/garbled files
        raise FormatError(path, f"not a readable PLY file ({type(exc).__name__}: {exc})",
                          expected="a binary little-endian PLY; the file may be truncated") from exc
    if ply.text or ply.byte_order != "<":
        kind = "ASCII" if ply.text else "big-endian"
        raise FormatError(path, f"PLY is {kind}", expected="binary_little_endian 1.0")
    if "vertex" not in [e.name for e in ply.elements]:
        raise FormatError(path, "no 'vertex' element", field="vertex")
    vertex = ply["vertex"]
    props = [p.name for p in vertex.properties]
    n_rest = sum(1 for p in props if p.startswith("f_rest_"))
    degree = {0: 0, 9: 1, 24: 2, 45: 3}.get(n_rest)
    if degree is None:
        raise FormatError(path, f"{n_rest} f_rest_* properties", field="f_rest",
                          expected="0, 9, 24 or 45 (SH degree 0-3)")
    expected = inria_property_names(degree, normals="nx" in props[3:6])
    head = props[: len(expected)]
    if head != expected:
        bad = next(i for i, (a, b) in enumerate(zip(head + [None] * len(expected), expected, strict=False)) if a != b)
        got = head[bad] if bad < len(head) else "<missing>"
        raise FormatError(path, f"property {bad} is '{got}'", field=expected[bad],
                          expected=f"the INRIA order {' '.join(expected[:9])} f_rest_* opacity "
                                   "scale_0..2 rot_0..3")
    for p in vertex.properties[: len(expected)]:
        if p.val_dtype not in ("f4", "float32", "float"):
            raise FormatError(path, f"property '{p.name}' has type {p.val_dtype}", field=p.name,
                              expected="float32")
    return vertex, degree, expected, props


def validate_ply(path: str | Path, chunk: int = 65_536) -> int:
    """Check a PLY as ``read_ply`` does without loading it: the header, then finite values
    and non-zero quaternions ``chunk`` rows at a time over a memory map. Returns the number
    of Gaussians (what the API's import checks a multi-gigabyte upload with)."""
    path = Path(path)
    vertex, _, expected, _ = open_ply(path, mmap=True)
    data = vertex.data
    groups = {"x/y/z": ["x", "y", "z"], "rot_*": [f"rot_{i}" for i in range(4)],
              "scale_*": [f"scale_{i}" for i in range(3)], "opacity": ["opacity"],
              "f_dc_*/f_rest_*": [n for n in expected if n.startswith(("f_dc_", "f_rest_"))]}
    for start in range(0, len(data), chunk):
        block = data[start:start + chunk]
        for group, names in groups.items():
            bad = ~np.all([np.isfinite(np.asarray(block[n], np.float32)) for n in names], axis=0)
            if bad.any():
                first = start + np.flatnonzero(bad)[0]
                raise FormatError(path, f"Gaussian(s) with NaN/Inf values, first at row {first}",
                                  field=group, expected="finite float32 values")
        q = np.stack([np.asarray(block[f"rot_{i}"], np.float32) for i in range(4)], axis=1)
        zero = np.linalg.norm(q, axis=1) == 0
        if zero.any():
            raise FormatError(path, f"zero quaternion(s), first at row {start + np.flatnonzero(zero)[0]}",
                              field="rot_0..3", expected="a non-zero quaternion w x y z")
    return len(data)


def read_ply(path: str | Path) -> GaussianScene:
    """Read an INRIA-layout PLY, refusing anything that breaks docs/formats.md."""
    path = Path(path)
    vertex, degree, expected, props = open_ply(path)
    data = vertex.data
    n = len(data)

    def column(name: str) -> npt.NDArray[np.float32]:
        return np.asarray(data[name], dtype=np.float32)

    means = np.stack([column("x"), column("y"), column("z")], axis=1)
    k = (degree + 1) ** 2
    sh = np.zeros((n, k, 3), np.float32)
    for c in range(3):
        sh[:, 0, c] = column(f"f_dc_{c}")
    if k > 1:
        rest = np.stack([column(f"f_rest_{i}") for i in range(3 * (k - 1))], axis=1)
        sh[:, 1:, :] = rest.reshape(n, 3, k - 1).transpose(0, 2, 1)
    scene = GaussianScene(
        means=means,
        quats=np.stack([column(f"rot_{i}") for i in range(4)], axis=1),
        log_scales=np.stack([column(f"scale_{i}") for i in range(3)], axis=1),
        opacity_logits=column("opacity"),
        sh=sh,
        extra={name: np.asarray(data[name]) for name in props[len(expected):]},
    )
    for name, arr in (("x/y/z", scene.means), ("rot_*", scene.quats), ("scale_*", scene.log_scales),
                      ("opacity", scene.opacity_logits), ("f_dc_*/f_rest_*", scene.sh)):
        bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
        if bad.any():
            rows = np.flatnonzero(bad)
            raise FormatError(path, f"{bad.sum()} Gaussian(s) with NaN/Inf values, first at row {rows[0]}",
                              field=name, expected="finite float32 values")
    zero_q = np.linalg.norm(scene.quats, axis=1) == 0
    if zero_q.any():
        raise FormatError(path, f"{zero_q.sum()} zero quaternion(s), first at row {np.flatnonzero(zero_q)[0]}",
                          field="rot_0..3", expected="a non-zero quaternion w x y z")
    return scene
