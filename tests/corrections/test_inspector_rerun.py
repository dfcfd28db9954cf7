"""The simulated inspector on a tiny corridor, end to end: the evaluation's edits to a correct
inventory made as edits, the corrected result evaluated again (metrics.json's edits_to_correct
is 0: the inventory is the truth), then a real re-run of the codebook with another tau_overlap:
every edit is applied there, its effect found on the re-run's corrected inventory, or listed as a
conflict; none is lost."""

from __future__ import annotations

from splatscan.codebook.build import CodebookParams, run_codebook
from splatscan.corrections import apply_edits, effect_found, load_base, materialise
from splatscan.evaluate.edits import planned_corrections, simulate_inspector
from splatscan.evaluate.run import run_evaluation
from splatscan.scene import ScanDir

COUNTED = ("total", "relabel", "delete", "merge", "split", "add")


def test_the_inspectors_edits_give_the_truth_and_survive_a_codebook_rerun(tiny, tmp_path):
    scan_root, out = tiny
    before, plan = planned_corrections(scan_root, out)
    edits, skipped = simulate_inspector(scan_root, out, plan)
    assert skipped == [] and len(edits) >= len(plan) == before["total"]  # an add may be made as a split

    corrected = tmp_path / "corrected"
    summary = materialise(scan_root, out, edits, corrected)
    assert summary["applied"] == len(edits) and summary["conflicts"] == []
    after, left = planned_corrections(scan_root, corrected)
    metrics = run_evaluation(scan_root, corrected, plot=False)
    assert {k: metrics["edits_to_correct"][k] for k in COUNTED} == {k: after[k] for k in COUNTED}
    # the tiny corridor's inventory is then correct: every true object of the test views one asset
    # with its label, no other asset
    assert after["total"] == 0 and left == [] and before["total"] > 0

    rerun = tmp_path / "rerun"
    run_codebook(scan_root, rerun, CodebookParams(tau_overlap=0.25))
    c = apply_edits(load_base(rerun, means=ScanDir(scan_root).gaussians().means), edits)
    conflicts = {x.edit_id: x.reason for x in c.conflicts}
    kept = [e.id for e in edits if e.id in c.applied and effect_found(c, e)]
    lost = [(e.kind, e.asset_ids) for e in edits if e.id not in conflicts and e.id not in kept]
    assert lost == [], (lost, conflicts)
    assert len(kept) + len(conflicts) == len(edits)
    assert set(conflicts.values()) <= {"not_found", "ambiguous", "already", "redirected", "invalid"}
    assert kept and c.n_edits == len(edits) and c.assets_corrected >= 1
