"""The default codebook and the register on a benchmark's scan, each run only where its output
is missing (a rerun of a bench reuses them). Shared by bench/checks.py and bench/design_check.py."""

from __future__ import annotations

import time
from pathlib import Path


def ensure_registered(scan: Path, out: Path, timings: dict[str, float]) -> None:
    """OUT/codebook.json and OUT/register/register.json, made where missing; the seconds each
    stage took go into ``timings`` (``codebook_s``, ``register_s``)."""
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.register.run import run_register

    if not (out / "codebook.json").is_file():
        t0 = time.perf_counter()
        run_codebook(scan, out, CodebookParams.from_preset("default"))
        timings["codebook_s"] = time.perf_counter() - t0
    if not (out / "register" / "register.json").is_file():
        t0 = time.perf_counter()
        run_register(scan, out)
        timings["register_s"] = time.perf_counter() - t0
