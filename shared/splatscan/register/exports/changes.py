"""What an export needs to know of a re-scan's comparison, per asset: the shape the exports
read (``compare.ids.AssetChange`` has it), so that the writers are typed without depending on
how a comparison is made."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol


class AssetChange(Protocol):
    """One asset's change since the baseline (see ``compare.ids.AssetChange``)."""

    @property
    def change(self) -> str | None: ...

    @property
    def baseline_asset_id(self) -> int | None: ...

    @property
    def displacement_m(self) -> tuple[float, float, float] | None: ...

    @property
    def distance_m(self) -> float | None: ...


ASSET_CHANGE_CLASSES = ("unchanged", "moved", "added", "relabelled", "unverified")
"""The change classes an asset of the re-scan carries (a removed one is not in it)."""

Changes = Mapping[int, AssetChange]
"""{asset id: its change} of a re-scan; None where no comparison applies."""
