"""Object keys. Every key derives from the scan and job ids, so a stage that runs twice
writes the same objects again instead of new ones."""


def scan_prefix(scan_id: str) -> str:
    return f"scans/{scan_id}/scan"


def source_key(scan_id: str, filename: str) -> str:
    return f"scans/{scan_id}/source/{filename}"


def result_prefix(scan_id: str, job_id: str) -> str:
    return f"scans/{scan_id}/results/{job_id}"
