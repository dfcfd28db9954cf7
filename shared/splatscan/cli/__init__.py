"""The ``splatscan`` command line. Each module in this package adds its own commands to
``splatscan.cli.app.app``; this entry imports them all, so a new stage needs no edit here."""

from __future__ import annotations

import importlib
import pkgutil
import sys

from splatscan.cli.app import app
from splatscan.errors import SplatScanError


def _load_commands() -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name != "app" and not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


def main() -> None:
    _load_commands()
    try:
        app()
    except SplatScanError as exc:  # a clear message, no traceback, for errors we raise on purpose
        from rich.console import Console

        Console(stderr=True).print(f"[bold red]error:[/] {exc}", highlight=False)
        sys.exit(2)


if __name__ == "__main__":
    main()
