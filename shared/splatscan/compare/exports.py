"""The register's exports of a re-scan: the result's comparison read here, in ``compare/``, and
handed to ``splatscan.register.exports`` as data (the register carried forward, the per-asset
changes), so that the exports never read a comparison themselves."""

from __future__ import annotations

from pathlib import Path

from splatscan.register import exports


def export(fmt: str, scan_root: str | Path, result_dir: str | Path, out: str | Path,
           comparison: str | Path | None = None) -> list[Path]:
    """Write the register of ``result_dir`` as ``fmt`` to ``out`` (``register.exports.export``).
    A re-scan's result (``comparison``, a ``splatscan compare`` folder, default the newest
    ``result_dir/comparisons/*/``) exports the baseline's GlobalIds for matched assets, IFC and
    COBie tag each asset with its stable id, and every format that carries changes writes each
    asset's change class, baseline asset id and a move's displacement (``compare.ids``); without
    a comparison the files are the plain export's. Returns the paths written."""
    from splatscan.register.model import read_register

    f = exports.export_format(fmt)
    register = read_register(result_dir)
    changes = None
    if f.changes:
        from splatscan.compare.ids import carry_forward_changes

        register, changes = carry_forward_changes(register, result_dir, comparison, tags=f.tags)
    return exports.export(f.name, scan_root, result_dir, out, register=register, changes=changes)
