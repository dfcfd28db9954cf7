"""Rasterizer settings: the INRIA 3DGS constants (gaga.md §5, §6, §8) in one frozen dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass

OUTPUTS = ("rgb", "alpha", "median_depth", "expected_depth", "median_index")


@dataclass(frozen=True)
class RasterConfig:
    """Defaults reproduce the INRIA rasterizer with Luiten's median depth.

    A Gaussian contributes to a pixel only if the pixel centre lies inside the square of
    half-side ``ceil(3 * sqrt(lambda_max))`` around its projected mean (the 3-sigma screen
    extent; INRIA rounds this out to whole 16x16 tiles, we cut it at the square so the result
    does not depend on the tile size) and its alpha is at least ``alpha_min``.
    """

    near: float = 0.2  # in_frustum: drop Gaussians with view-space z <= near
    jacobian_clamp: float = 1.3  # x/z, y/z clamped to +-clamp * tan(fov/2) before building J
    lowpass: float = 0.3  # added to the diagonal of the 2D covariance (pixels^2)
    sigma_extent: float = 3.0  # screen radius = ceil(sigma_extent * sqrt(lambda_max))
    alpha_min: float = 1.0 / 255.0  # contributions with smaller alpha are skipped
    alpha_max: float = 0.99
    transmittance_min: float = 1e-4  # a pixel stops before T would fall below this
    median_transmittance: float = 0.5  # median depth: the Gaussian where T crosses this
    tile_size: int = 16

    def to_dict(self) -> dict:
        return asdict(self)


DEFAULT_CONFIG = RasterConfig()


def check_outputs(outputs) -> tuple[str, ...]:
    from splatscan.errors import InputError

    outputs = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    unknown = [o for o in outputs if o not in OUTPUTS]
    if unknown or not outputs:
        raise InputError(f"rasterize: unknown output(s) {unknown or '(none given)'}; choose from {list(OUTPUTS)}")
    return outputs
