import json

import pytest
from typer.testing import CliRunner

from splatscan.errors import FormatError, InputError
from splatscan.evaluate.run import run_evaluation, run_per_view_evaluation

from .helpers import rect, standard_scene, view_masks, write_result


def write_gt_assoc(scan, assoc):
    for v, items in assoc.items():
        view_masks(v, items, scores=False).write(scan.root / "gt" / "association" / f"{v}.json")


def test_perfect_result_directory(tmp_path):
    scan, assoc, boxes = standard_scene(tmp_path)
    out = tmp_path / "out"
    write_result(out, {v: [(10 + i, lab, m) for i, lab, m in items] for v, items in assoc.items()},
                 {v: [(lab, b, 0.8) for lab, b, _ in items] for v, items in boxes.items()})
    m = run_evaluation(scan.root, out)
    assert m["association"]["pooled"]["f1"] == 1.0 and m["association"]["gaga_per_view_mean"]["f1"] == 1.0
    assert m["association"]["unique_ids"] == {"ground_truth": 2, "predicted": 2}
    assert m["association"]["errors"]["gt"]["matched"] == 2 and m["association"]["errors"]["merging_ids"] == 0
    assert "association_errors_plot" not in m  # nothing wrong to show
    assert m["detection"]["map50"] == 1.0 and m["detection"]["mlamr"] < 1e-9
    assert json.loads((out / "metrics.json").read_text())["association"]["pooled"]["tp"] == 2
    assert (out / "temporal_f1.png").stat().st_size > 1000
    assert m["association"]["temporal_f1"]["10"]["windows"][0]["partial"] is True


def test_merged_ids_are_shown_in_the_error_figure(tmp_path):
    scan, assoc, boxes = standard_scene(tmp_path)
    out = tmp_path / "out"
    write_result(out, {v: [(7, lab, m) for _, lab, m in items] for v, items in assoc.items()}, {})  # one id for all
    m = run_evaluation(scan.root, out)
    assert m["association"]["errors"]["merging_ids"] == 1
    assert m["association_errors_plot"] == str(out / "association_errors.png")
    assert (out / "association_errors.png").stat().st_size > 1000


def test_per_view_baseline_scores_input_masks(tmp_path):
    scan, assoc, boxes = standard_scene(tmp_path)
    m = run_per_view_evaluation(scan.root)
    # the input masks are the true rectangles: mask boxes equal the GT boxes
    assert m["detection"]["map50"] == 1.0 and m["method"] == "per-view"


def test_missing_and_malformed_inputs_give_clear_errors(tmp_path):
    scan, assoc, boxes = standard_scene(tmp_path)
    out = tmp_path / "out"
    views = list(assoc)
    write_result(out, {}, {})
    (out / "masks").rmdir()
    with pytest.raises(FormatError, match=r"out/masks.*folder not found"):
        run_evaluation(scan.root, out, plot=False)
    # a view without a result file is a view where nothing was predicted
    write_result(out, {v: assoc[v] for v in views[:-1]}, {})
    m = run_evaluation(scan.root, out, plot=False)
    assert m["association"]["views_without_result_masks"] == [views[-1]]
    assert m["association"]["pooled"]["miou"] == pytest.approx(3 / 4)
    (scan.root / "gt" / "association" / f"{views[0]}.json").unlink()
    with pytest.raises(FormatError, match=rf"association/{views[0]}.json.*file not found"):
        run_evaluation(scan.root, out, plot=False)
    write_gt_assoc(scan, assoc)
    write_result(out, assoc, {})
    (out / "detections.json").unlink()
    with pytest.raises(FormatError, match="detections.json"):
        run_evaluation(scan.root, out, plot=False)
    (out / "detections.json").write_text(json.dumps({views[0]: [{"label": "door", "bbox": [0, 0], "score": 1}]}))
    with pytest.raises(FormatError, match=r"bbox"):
        run_evaluation(scan.root, out, plot=False)
    (out / "detections.json").write_text("{}")
    bad = json.loads((out / "masks" / f"{views[0]}.json").read_text())
    bad["masks"][0]["label"] = "sofa"
    (out / "masks" / f"{views[0]}.json").write_text(json.dumps(bad))
    with pytest.raises(FormatError, match="unknown label 'sofa'"):
        run_evaluation(scan.root, out, plot=False)
    with pytest.raises(InputError, match="result directory not found"):
        run_evaluation(scan.root, tmp_path / "nope")
    (scan.root / "gt" / "test_views.txt").write_text("v000\nnot_a_view\n")
    with pytest.raises(FormatError, match="not_a_view"):
        run_evaluation(scan.root, out)


def test_cli_evaluate(tmp_path):
    from splatscan.cli import _load_commands
    from splatscan.cli.app import app

    _load_commands()
    scan, assoc, boxes = standard_scene(tmp_path)
    out = tmp_path / "out"
    # the prediction drops the window in the last view
    last = list(assoc)[-1]
    masks = dict(assoc)
    masks[last] = [(1, "door", rect(2, 2, 10, 16))]
    write_result(out, masks, {v: [(lab, b, 0.8) for lab, b, _ in items] for v, items in boxes.items()})
    res = CliRunner().invoke(app, ["evaluate", str(scan.root), str(out), "--json", str(tmp_path / "m.json")])
    assert res.exit_code == 0, res.output
    assert "Mask association" in res.output and "AP@0.5" in res.output
    assert json.loads((tmp_path / "m.json").read_text())["association"]["pooled"]["f1"] == 1.0
    res = CliRunner().invoke(app, ["evaluate", str(scan.root), "--per-view"])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, ["evaluate", str(scan.root)])
    assert res.exit_code != 0
