"""The design check as a job stage (``design_check``): the scan's uploaded design model
(``PUT /v1/scans/{id}/design``) against the register of the job's result. The worker fills
``design`` with its local copy of the model; a client never names a file (docs/jobs.md)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from splatscan.design.params import DesignParams
from splatscan.design.run import run_design_check
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress


@dataclass(frozen=True)
class DesignStageParams(DesignParams):
    design: str = ""
    """The design model's local copy (filled by the worker, or given to ``splatscan run``)."""

    def checking(self) -> DesignParams:
        names = set(DesignParams.__dataclass_fields__)
        return DesignParams(**{k: v for k, v in self.to_dict().items() if k in names})


def run_design_check_stage(scan_root: str | Path, out_root: str | Path, params: DesignStageParams,
                           progress: ProgressFn = no_progress) -> dict:
    """The stage entry: writes ``out_root/design/`` (design_check.json, .csv, plans, BCF)."""
    if not params.design or not Path(params.design).is_file():
        raise InputError("the design check needs the scan's design model: upload it with "
                         "PUT /v1/scans/{id}/design (an IFC STEP file), then run the design_check stage")
    return run_design_check(scan_root, out_root, params.design, params.checking(), progress)
