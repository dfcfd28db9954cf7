"""What bench/results publishes names no machine: no absolute paths of the computer that ran a bench
(bench/_results.py writes them as ``<work>/…`` or repository-relative), no history in file names."""

from __future__ import annotations

import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "bench" / "results"
MACHINE_PATH = re.compile(
    r"(?<![\w.~/\\:<>-])/(?:tmp|work|root|home|var|mnt|srv|data|scratch)/[^\s'\"`,;()\[\]{}<>|=]+")
HISTORY_NAME = re.compile(r"(?:^|[_-])(?:stop|session|issue)[_-]?\d+", re.IGNORECASE)


def result_files() -> list[Path]:
    return sorted(p for p in RESULTS.rglob("*") if p.is_file() and p.suffix in (".json", ".md", ".txt"))


def test_results_hold_no_machine_paths():
    found = {}
    for path in result_files():
        hits = MACHINE_PATH.findall(path.read_text(errors="replace"))
        if hits:
            found[str(path.relative_to(RESULTS))] = sorted(set(hits))[:3]
    assert not found, f"machine paths in bench/results (write results through bench/_results.write_json): {found}"


def test_result_file_names_carry_dates_not_history():
    named = [p.name for p in RESULTS.rglob("*") if HISTORY_NAME.search(p.stem)]
    assert not named, f"result files named after history, not dates: {named}"


def test_the_path_rule_catches_what_it_should():
    assert MACHINE_PATH.search('"scan": "/tmp/paper/office/seed0/scan"')
    assert MACHINE_PATH.search("from /work/main/bench")
    assert not MACHINE_PATH.search('"scan": "<work>/office/seed0/scan"')
    assert not MACHINE_PATH.search('"route": "/v1/scans/3/assets"')
