"""Exports of a registered result (docs/register.md, "Exports").

``export(fmt, scan_root, result_dir, out)`` writes format ``fmt`` to ``out`` (a file or a
folder, per the table in docs/register.md) and returns the paths written."""

from __future__ import annotations

from pathlib import Path

from splatscan.errors import InputError

EXPORT_FORMATS = ("ifc", "cobie", "cobie-csv", "geojson", "csv", "ply")

# format -> (media type, file suffix); suffix None: the export is a folder (the REST API sends
# it zipped, hence application/zip)
MEDIA_TYPES: dict[str, tuple[str, str | None]] = {
    "ifc": ("application/x-step", ".ifc"),
    "cobie": ("application/vnd.openxmlformats-officedocument.spreadsheetml.sheet", ".xlsx"),
    "cobie-csv": ("application/zip", None),
    "geojson": ("application/zip", None),
    "csv": ("text/csv", ".csv"),
    "ply": ("application/zip", None),
}


def output_path(fmt: str, out: str | Path, scan_name: str = "register") -> Path:
    """Where format ``fmt`` goes for ``--out out``: a file format given an existing folder
    writes ``<folder>/<scan name><suffix>`` in it; a folder format refuses an existing file."""
    out = Path(out)
    suffix = MEDIA_TYPES[fmt][1]
    if suffix is None:
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: is a file; the {fmt} export is a folder, give a folder path")
        return out
    if out.is_dir():
        return out / f"{scan_name or 'register'}{suffix}"
    return out


def export(fmt: str, scan_root: str | Path, result_dir: str | Path, out: str | Path,
           comparison: str | Path | None = None) -> list[Path]:
    """Write the register of ``result_dir`` (``OUT/register/register.json``) as ``fmt`` to
    ``out``; ``scan_root`` is the scan directory (read by ``ply`` only, for gaussians.ply).
    A re-scan's result (``comparison``, a ``splatscan compare`` folder, default the newest
    ``result_dir/comparisons/*/``) exports the baseline's GlobalIds for matched assets, IFC and
    COBie tag each asset with its stable id, and every format but ``ply`` carries each asset's
    change class, baseline asset id and a move's displacement (``splatscan.compare.ids``;
    without a comparison the files are as before).
    Returns the paths written (files; for a folder format, the files in it)."""
    if fmt not in EXPORT_FORMATS:
        raise InputError(f"unknown export format {fmt!r}; expected one of {', '.join(EXPORT_FORMATS)}")
    from splatscan.register.model import read_register

    register = read_register(result_dir)
    changes = None  # {asset id: compare.ids.AssetChange} when a comparison applies
    if fmt != "ply":  # per-asset PLYs are named by codebook id, as object_gaussians.npz holds them
        from splatscan.compare.ids import carry_forward_changes

        register, changes = carry_forward_changes(register, result_dir, comparison,
                                                  tags=fmt in ("ifc", "cobie", "cobie-csv"))
    path = output_path(fmt, out, register.scan)
    if fmt == "ifc":
        from splatscan.register.exports.ifc import export_ifc

        return export_ifc(register, result_dir, path, changes=changes)
    if fmt == "cobie":
        from splatscan.register.exports.cobie import export_cobie

        return export_cobie(register, result_dir, path, changes=changes)
    if fmt == "cobie-csv":
        from splatscan.register.exports.cobie import export_cobie_csv

        return export_cobie_csv(register, result_dir, path, changes=changes)
    if fmt == "geojson":
        from splatscan.register.exports.geojson import export_geojson

        return export_geojson(register, result_dir, path, changes=changes)
    if fmt == "csv":
        from splatscan.register.exports.table import export_csv

        return export_csv(register, result_dir, path, changes=changes)
    from splatscan.register.exports.ply import export_ply

    return export_ply(register, scan_root, result_dir, path)
