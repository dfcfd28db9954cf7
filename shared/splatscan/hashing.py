"""The SHA-256 of a file, read in blocks (videos, design models, model weights)."""

from __future__ import annotations

import hashlib
from pathlib import Path

BLOCK = 8 << 20


def file_sha256(path: str | Path) -> str:
    """The hex SHA-256 of the file at ``path``."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(BLOCK):
            digest.update(chunk)
    return digest.hexdigest()
