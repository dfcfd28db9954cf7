"""Re-scan comparison: align a new capture to a baseline (7-DoF similarity), match their assets
and classify what changed (docs/rescans.md). The stage entry is ``run_comparison``."""

from splatscan.compare.params import CompareParams

__all__ = ["CompareParams"]
