"""Packing scan folders as upload archives."""

import io
import tarfile
from pathlib import Path


def tar_gz(root: Path, only: tuple[str, ...] | None = None) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for p in sorted(root.rglob("*")):
            rel = p.relative_to(root).as_posix()
            if p.is_file() and (only is None or rel.split("/")[0] in only):
                tar.add(p, arcname=f"scan/{rel}")
    return buf.getvalue()
