"""The comparison worker: re-scans compared with their baseline (docs/rescans.md)."""
