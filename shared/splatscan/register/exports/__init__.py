"""Exports of a registered result (docs/register.md, "Exports"): one ``ExportFormat`` per format
in ``FORMATS``, which the CLI (``splatscan export``), the REST API (``GET /v1/export-formats``,
``GET /v1/scans/{id}/exports/{format}``), the web app's downloads and the docs read.

``export(fmt, scan_root, result_dir, out)`` writes format ``fmt`` to ``out`` (a file or a
folder, per the format) and returns the paths written. A re-scan's changes come as data
(``changes``, ``register``): ``splatscan.compare.exports.export`` reads them from the result's
comparison and calls this one, so that the register's exports know nothing of how a comparison
is made.

A new format is its writer module here and one ``ExportFormat`` in ``FORMATS``
(docs/CONVENTIONS.md)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from splatscan.errors import InputError

if TYPE_CHECKING:
    from splatscan.register.exports.changes import Changes
    from splatscan.register.model import Register


@dataclass(frozen=True)
class ExportInput:
    """What a writer gets: the register (with a re-scan's ids carried forward, if any), its
    result and scan folders, where to write, and the per-asset changes (None: no comparison)."""

    register: Register
    scan_root: Path
    result_dir: Path
    out: Path
    changes: Changes | None = None


Writer = Callable[[ExportInput], list[Path]]


@dataclass(frozen=True)
class ExportFormat:
    name: str
    """What ``--format``, the API's ``{format}`` and the web app call it."""
    title: str
    """One line for listings: what the user gets."""
    media_type: str
    """The media type of the file; a folder format's download is a .zip (``download_media_type``)."""
    suffix: str | None
    """The file's suffix (".ifc"); None: the export is a folder."""
    writer: str | Writer
    """``module:function`` (imported when the format is written) or the function, ``fn(ExportInput)``."""
    changes: bool = True
    """Carries a re-scan's changes (change class, baseline id, displacement) and baseline GlobalIds."""
    tags: bool = False
    """With ``changes``: the assets are tagged with their stable ids (IFC, COBie)."""
    scan_files: tuple[str, ...] = ("scan.json",)
    """What the writer reads of the scan (the API fetches only these)."""

    @property
    def folder(self) -> bool:
        return self.suffix is None

    @property
    def download_media_type(self) -> str:
        return "application/zip" if self.folder else self.media_type

    @property
    def download_suffix(self) -> str:
        """The downloaded file's suffix, without the dot: ``ifc``; ``geojson.zip`` for a folder."""
        return f"{self.name}.zip" if self.suffix is None else self.suffix.lstrip(".")

    def file_name(self, base: str) -> str:
        """``<base>.<download suffix>``: the name a download or an export into a folder gets."""
        return f"{base}.{self.download_suffix}"

    def write(self, job: ExportInput) -> list[Path]:
        writer = self.writer
        if isinstance(writer, str):
            module, _, function = writer.partition(":")
            writer = getattr(importlib.import_module(module), function)
        return writer(job)

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "title": self.title, "media_type": self.download_media_type,
                "file_suffix": self.download_suffix, "folder": self.folder, "carries_changes": self.changes}


def _ifc(x: ExportInput) -> list[Path]:
    from splatscan.register.exports.ifc import export_ifc

    return export_ifc(x.register, x.result_dir, x.out, changes=x.changes)


def _cobie(x: ExportInput) -> list[Path]:
    from splatscan.register.exports.cobie import export_cobie

    return export_cobie(x.register, x.result_dir, x.out, changes=x.changes)


def _cobie_csv(x: ExportInput) -> list[Path]:
    from splatscan.register.exports.cobie import export_cobie_csv

    return export_cobie_csv(x.register, x.result_dir, x.out, changes=x.changes)


def _geojson(x: ExportInput) -> list[Path]:
    from splatscan.register.exports.geojson import export_geojson

    return export_geojson(x.register, x.result_dir, x.out, changes=x.changes)


def _csv(x: ExportInput) -> list[Path]:
    from splatscan.register.exports.table import export_csv

    return export_csv(x.register, x.result_dir, x.out, changes=x.changes)


def _ply(x: ExportInput) -> list[Path]:
    from splatscan.register.exports.ply import export_ply

    return export_ply(x.register, x.scan_root, x.result_dir, x.out)


XLSX = "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet"
FORMATS: dict[str, ExportFormat] = {f.name: f for f in (
    ExportFormat("ifc", "IFC4", "application/x-step", ".ifc", _ifc, tags=True),
    ExportFormat("cobie", "COBie (.xlsx)", XLSX, ".xlsx", _cobie, tags=True),
    ExportFormat("cobie-csv", "COBie CSV (.zip)", "text/csv", None, _cobie_csv, tags=True),
    ExportFormat("geojson", "GeoJSON (.zip)", "application/geo+json", None, _geojson),
    ExportFormat("csv", "CSV", "text/csv", ".csv", _csv),
    # per-asset PLYs are named by codebook id, as object_gaussians.npz holds them: no ids carried forward
    ExportFormat("ply", "PLY per asset (.zip)", "application/octet-stream", None, _ply, changes=False,
                 scan_files=("scan.json", "gaussians.ply")),
)}


def names() -> tuple[str, ...]:
    """The formats' names, in their listing order (``add_format``'s too)."""
    return tuple(FORMATS)


def add_format(fmt: ExportFormat) -> ExportFormat:
    """Register ``fmt`` (a format from outside this package: a plugin, a test); a name already
    taken is refused."""
    if fmt.name in FORMATS:
        raise InputError(f"export format {fmt.name!r} exists already")
    FORMATS[fmt.name] = fmt
    return fmt


def remove_format(name: str) -> None:
    FORMATS.pop(name, None)


def export_format(name: str) -> ExportFormat:
    """The format ``name``; an unknown one is refused with the list of formats."""
    try:
        return FORMATS[name]
    except KeyError:
        raise InputError(f"unknown export format {name!r}; expected one of {', '.join(FORMATS)}") from None


def output_path(fmt: str | ExportFormat, out: str | Path, scan_name: str = "register") -> Path:
    """Where format ``fmt`` goes for ``--out out``: a file format given an existing folder
    writes ``<folder>/<scan name><suffix>`` in it; a folder format refuses an existing file."""
    f = fmt if isinstance(fmt, ExportFormat) else export_format(fmt)
    out = Path(out)
    if f.suffix is None:
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: is a file; the {f.name} export is a folder, give a folder path")
        return out
    if out.is_dir():
        return out / f"{scan_name or 'register'}{f.suffix}"
    return out


def export(fmt: str, scan_root: str | Path, result_dir: str | Path, out: str | Path, *,
           register: Register | None = None, changes: Changes | None = None) -> list[Path]:
    """Write the register of ``result_dir`` (``OUT/register/register.json``, or ``register``
    when given: a re-scan's, its ids carried forward) as ``fmt`` to ``out``; ``scan_root`` is the
    scan directory (read by ``ply`` only, for gaussians.ply). ``changes``: {asset id: its change
    since the baseline} of a re-scan, written by every format that carries changes.
    Returns the paths written (files; for a folder format, the files in it)."""
    f = export_format(fmt)
    if register is None:
        from splatscan.register.model import read_register

        register = read_register(result_dir)
    path = output_path(f, out, register.scan)
    return f.write(ExportInput(register, Path(scan_root), Path(result_dir), path,
                               changes if f.changes else None))

