import json

import pytest

from splatscan.evaluate import paper
from splatscan.evaluate.tables import fmt, stat

from .helpers import make_scan, rect, view_masks, write_gt, write_result


def test_stat_and_format():
    s = stat([0.5, 0.7, None])
    assert s["n"] == 2 and s["mean"] == pytest.approx(0.6) and s["spread"] == pytest.approx(0.1414, abs=1e-3)
    assert fmt(s) == "60.00 ± 14.14"
    assert fmt(stat([0.25])) == "25.00"
    assert fmt(stat([])) == "—"


def _fake_synth(scan_root, preset, size, seed, noise="paper"):
    scan = make_scan(scan_root, n_views=6)
    objs = {1: "door", 2: "window", 3: "door"}
    masks = {1: rect(1, 1, 8, 14), 2: rect(12, 2, 6, 6), 3: rect(20, 2 + seed, 9, 14)}
    assoc = {v: [(i, objs[i], masks[i]) for i in objs] for v in scan.view_names}
    boxes = {v: [(objs[i], (float(m.any(0).argmax()), float(m.any(1).argmax()), float(m.any(0).sum()),
                            float(m.any(1).sum())), i) for i, m in masks.items()] for v in scan.view_names}
    write_gt(scan, objs, assoc, boxes, scan.view_names)
    for v in scan.view_names:  # the detector misses the window in odd views
        items = [(i, objs[i], masks[i]) for i in objs if not (i == 2 and int(v[1:]) % 2)]
        scan.write_masks(view_masks(v, items))
    return {"views": 6}


def _fake_codebook(scan_root, out_root, params):
    from splatscan.scene import ScanDir

    method, without = params.method, params.without

    scan = ScanDir(scan_root)
    assoc = {v: [(m.id, m.label, m.decode()) for m in scan.gt.association(v).masks] for v in scan.view_names}
    if method == "gaga":  # over-merges the window and the second door
        masks = {v: [(2 if i == 3 else i, lab, m) for i, lab, m in items] for v, items in assoc.items()}
    elif "semantic" in without or params.tau_overlap == 0:  # merges the two doors
        masks = {v: [(1 if i == 3 else i, lab, m) for i, lab, m in items] for v, items in assoc.items()}
    else:
        masks = assoc
    boxes = json.loads((scan.root / "gt" / "boxes.json").read_text())
    dets = {v: [(b["label"], b["bbox"], 0.9) for b in bs] for v, bs in boxes.items()}
    write_result(out_root, masks, dets)
    return {"method": method}


def test_paper_bench_tables_and_figures(tmp_path, monkeypatch):
    monkeypatch.setattr(paper, "synthesize", _fake_synth)
    monkeypatch.setattr(paper, "build_codebook", _fake_codebook)
    monkeypatch.setattr(paper, "prepare_depth", lambda root, params: 0)
    params = paper.PaperBenchParams(seeds=(0, 1), ablations=("semantic", "depth"), n_qualitative_views=2, warmup=False,
                                    variants=(paper.parse_variant("loose:tau_overlap=0"),))
    doc = paper.run_paper_bench(tmp_path / "bench", params, log=lambda m: None)
    t4 = doc["tables"]["table4_association"]
    # gaga: door 3 (126 px) + window (36 px): IoU 0.78
    assert t4["ours"]["f1"]["mean"] == 1.0 and t4["gaga"]["f1"]["mean"] == pytest.approx(0.8)
    assert doc["tables"]["table5_unique_ids"]["gaga"]["mean"] == 2.0
    assert t4["loose"]["f1"]["mean"] < 1.0 and doc["tables"]["table5_unique_ids"]["loose"]["mean"] == 2.0
    assert doc["params"]["variants"] == {"loose": {"tau_overlap": "0"}}
    assert doc["tables"]["table5_unique_ids"]["ground_truth"]["mean"] == 3.0
    # GAGA's id 2 holds the window and the second door; ours merges nothing
    assert doc["tables"]["association_errors"]["gaga"]["merging_ids"]["mean"] == 1.0
    assert doc["tables"]["association_errors"]["ours"]["gt_merged"]["mean"] == 0.0
    t6 = doc["tables"]["table6_detection"]
    assert t6["ours"]["map50"]["mean"] == 1.0 and t6["per-view"]["map50"]["mean"] < 1.0
    t7 = doc["tables"]["table7_ablation"]
    assert t7["ours-without-semantic"]["f1"]["mean"] < t7["ours"]["f1"]["mean"]
    md = (tmp_path / "bench" / "paper.md").read_text()
    for title in ("Table 4", "Table 5", "Table 6", "Table 7", "w/o semantic constraint", "± 0.00",
                  "loose = tau_overlap=0"):
        assert title in md
    for name in ("temporal_f1_seed0.png", "qualitative_masks_seed0.png", "qualitative_boxes_seed1.png",
                 "association_errors_gaga_seed0.png"):
        assert (tmp_path / "bench" / name).stat().st_size > 2000
    assert doc["ratios"]["per_seed"][0]["f1_ours_over_gaga"] == pytest.approx(1.25)
    assert all("qualitative_error" not in r for r in [doc["runs"][0]["figures"]])
    assert doc["runs"][0]["figures"]["temporal_f1"] == "temporal_f1_seed0.png"  # relative: the folder can move
    assert "`temporal_f1_seed0.png`" in md


def test_variants_are_checked_before_any_work():
    from splatscan.errors import InputError

    assert paper.parse_variant("sep:separate_in_view=on, tau_spatial=0.4") == \
        ("sep", (("separate_in_view", "on"), ("tau_spatial", "0.4")))
    for bad, msg in (("sep", "NAME:key=value"), ("sep:oops", "NAME:key=value"), ("gaga:tau_spatial=0.4", "taken"),
                     ("x:no_such=1", "unknown codebook parameter"), ("x:tau_spatial=2", r"tau_spatial = 2.0")):
        with pytest.raises(InputError, match=msg):
            paper.parse_variant(bad)


def test_paper_bench_tables_are_the_runs_metrics_on_real_tiny_scans(tmp_path):
    """No fakes: tiny synthetic scans, the real codebook, GAGA and one ablation. Every number of
    Tables 4-6 is recomputed here from the result directories the bench left (run_evaluation)
    and must match, mean over the seeds included."""
    from splatscan.evaluate.run import run_evaluation, run_per_view_evaluation

    params = paper.PaperBenchParams(size="tiny", seeds=(0, 1), ablations=("semantic",), n_qualitative_views=1,
                                    warmup=False)
    doc = paper.run_paper_bench(tmp_path / "bench", params, log=lambda m: None)
    t4, t5, t6 = (doc["tables"][k] for k in ("table4_association", "table5_unique_ids", "table6_detection"))
    for name, row in (("ours", "ours"), ("gaga", "gaga"), ("ours-without-semantic", "ours-without-semantic")):
        f1, ids, map50 = [], [], []
        for seed in (0, 1):
            scan, out = tmp_path / "bench" / f"seed{seed}" / "scan", tmp_path / "bench" / f"seed{seed}" / name
            m = run_evaluation(scan, out, plot=False)
            f1.append(m["association"]["pooled"]["f1"])
            ids.append(m["association"]["unique_ids"]["predicted"])
            map50.append(m["detection"]["map50"])
        table = doc["tables"]["table7_ablation"] if name.startswith("ours-without") else t4
        assert table[row]["f1"]["mean"] == pytest.approx(sum(f1) / 2), name
        if not name.startswith("ours-without"):
            assert t5[row]["mean"] == pytest.approx(sum(ids) / 2) and t6[row]["map50"]["mean"] == pytest.approx(
                sum(map50) / 2), name
    pv = [run_per_view_evaluation(tmp_path / "bench" / f"seed{s}" / "scan")["detection"]["map50"] for s in (0, 1)]
    assert t6["per-view"]["map50"]["mean"] == pytest.approx(sum(pv) / 2)
    assert doc["params"]["codebook_preset"] == "paper"
