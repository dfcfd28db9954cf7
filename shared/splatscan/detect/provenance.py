"""SHA-256 of the model files a detection run used, for the job's reproducibility record."""

from __future__ import annotations

import hashlib
from pathlib import Path

from splatscan.hashing import file_sha256

# the files of a transformers model folder that decide its outputs
_OWLV2_FILES = ("config.json", "model.safetensors", "pytorch_model.bin", "preprocessor_config.json",
                "tokenizer.json", "vocab.json", "merges.txt")


def checkpoint_hashes(owlv2_dir: str | Path, sam_checkpoint: str | Path) -> dict[str, str]:
    """{"sam": sha256 of the checkpoint, "owlv2": sha256 over the model folder's files that
    exist among config, weights and tokenizer/processor files, in a fixed order}."""
    folder = Path(owlv2_dir)
    h = hashlib.sha256()
    for name in _OWLV2_FILES:
        p = folder / name
        if p.is_file():
            h.update(name.encode())
            h.update(file_sha256(p).encode())
    return {"owlv2": h.hexdigest(), "sam": file_sha256(sam_checkpoint)}
