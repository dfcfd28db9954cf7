"""A stage worker (``services.worker.main``) with a test hook: when ``$RELIABILITY_DIR/arm-<stage>``
exists, the next run of that stage stops half-way (at its first progress report past 0 but
before 1), writes ``paused-<stage>`` (pid, scan dir) and waits until ``release-<stage>``
appears, so a test can kill -9 the process, restart Redis or cut the database at a known
point in the middle of a stage. Unarmed, the worker is the production one."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from splatscan import pipeline  # noqa: E402

CONTROL = Path(os.environ["RELIABILITY_DIR"])
_run_stage = pipeline.run_stage


def _pause(stage: str, scan_root) -> None:
    (CONTROL / f"paused-{stage}").write_text(f"{os.getpid()} {scan_root}")
    release = CONTROL / f"release-{stage}"
    while not release.exists():
        time.sleep(0.1)
    release.unlink(missing_ok=True)
    (CONTROL / f"paused-{stage}").unlink(missing_ok=True)


def run_stage(stage, *, progress, scan_root, **kwargs):
    arm = CONTROL / f"arm-{stage}"
    if not arm.exists():
        return _run_stage(stage, progress=progress, scan_root=scan_root, **kwargs)
    arm.unlink(missing_ok=True)
    state = {"paused": False}

    def hooked(fraction, message=""):
        progress(fraction, message)
        if not state["paused"] and 0.0 < fraction < 1.0:
            state["paused"] = True
            _pause(stage, scan_root)

    result = _run_stage(stage, progress=hooked, scan_root=scan_root, **kwargs)
    if not state["paused"]:  # the stage reported no intermediate progress: pause at its end
        _pause(stage, scan_root)
    return result


pipeline.run_stage = run_stage

if __name__ == "__main__":
    from services.worker import main

    main(sys.argv[1], sys.argv[2:])
