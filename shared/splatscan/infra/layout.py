"""Object keys. A scan's files are named by its manifest (``scanstore.py``) and live under
``files/<token>/``, one token per published version; results are per job, so a stage that
runs twice writes the same result objects again instead of new ones."""


def manifest_key(scan_id: str) -> str:
    return f"scans/{scan_id}/manifest.json"


def files_root(scan_id: str) -> str:
    return f"scans/{scan_id}/files"


def files_prefix(scan_id: str, token: str) -> str:
    return f"{files_root(scan_id)}/{token}"


def scan_prefix(scan_id: str) -> str:
    """Where scans published before the manifest keep their files (read, never written)."""
    return f"scans/{scan_id}/scan"


def source_key(scan_id: str, filename: str) -> str:
    return f"scans/{scan_id}/source/{filename}"


def scan_root(scan_id: str) -> str:
    return f"scans/{scan_id}"


def result_prefix(scan_id: str, job_id: str) -> str:
    return f"scans/{scan_id}/results/{job_id}"


RESULT_EXPORTS = "exports"  # under a result prefix: the API's built exports (never a stage's input)


def export_prefix(scan_id: str, job_id: str) -> str:
    """Where the API keeps the register exports it built for job ``job_id``'s result."""
    return f"{result_prefix(scan_id, job_id)}/{RESULT_EXPORTS}"


def local_scan_dir(work_dir, scan_id: str):
    """A worker's local copy of a scan and its results, under its work folder (a cache)."""
    from pathlib import Path

    return Path(work_dir) / "scans" / scan_id
