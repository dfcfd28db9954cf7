"""An interrupted synthesis, resumed, gives the files one uninterrupted run gives."""

import hashlib
import json

import pytest

from splatscan.errors import InputError
from splatscan.synthetic.generate import JOURNAL, generate_scan


class _Stop(Exception):
    pass


def _files(root):
    return {str(p.relative_to(root)): hashlib.md5(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file() and p.name != "synth_summary.json"}


def _summary(root):
    doc = json.loads((root / "synth_summary.json").read_text())
    return {k: v for k, v in doc.items() if k not in ("timings_s", "scan")}


def test_a_resumed_synthesis_renders_only_the_views_left_and_equals_an_uninterrupted_one(tmp_path, corridor_scan):
    whole, _ = corridor_scan  # corridor tiny, seed 3, paper noise, contact sheet
    part = tmp_path / "part"

    def stop_after_two_frames(fraction, message=""):
        if message.startswith("rendered 16/"):
            raise _Stop

    with pytest.raises(_Stop):
        generate_scan(part, "corridor", "tiny", seed=3, noise="paper", progress=stop_after_two_frames)
    assert not (part / "synth_summary.json").exists()
    assert len((part / JOURNAL).read_text().splitlines()) == 1 + 16  # the splat, then one line per view

    rendered = []
    generate_scan(part, "corridor", "tiny", seed=3, noise="paper", resume=True,
                  progress=lambda f, m="": rendered.append(m) if m.startswith("resuming") else None)
    assert rendered == ["resuming: 16/48 views already rendered"]
    assert not (part / JOURNAL).exists()
    assert _files(part) == _files(whole)  # images, masks, gt/, the splat and the contact sheet, byte for byte
    assert _summary(part) == _summary(whole)

    again = generate_scan(part, "corridor", "tiny", seed=3, noise="paper", resume=True)  # finished: left as it is
    assert again["views"] == 48 and _files(part) == _files(whole)


def test_resume_refuses_a_folder_made_with_other_arguments(tmp_path, corridor_scan):
    whole, _ = corridor_scan
    with pytest.raises(InputError, match="same arguments.*--overwrite"):
        generate_scan(whole, "corridor", "tiny", seed=4, noise="paper", resume=True)
    (tmp_path / "scan.json").write_text(json.dumps({"name": "a real capture"}))
    with pytest.raises(InputError, match="no synthetic scan"):
        generate_scan(tmp_path, "corridor", "tiny", seed=3, noise="paper", resume=True)


def test_views_rendered_side_by_side_give_the_files_of_one_after_another(tmp_path, monkeypatch):
    from splatscan.threads import THREADS_ENV

    roots = {}
    for threads in ("1", "3"):
        monkeypatch.setenv(THREADS_ENV, threads)
        roots[threads] = tmp_path / f"t{threads}"
        generate_scan(roots[threads], "office", "tiny", seed=5, noise="paper", contact_sheet=False)
    assert _files(roots["1"]) == _files(roots["3"])
    journal_free = [p for p in roots["3"].rglob(JOURNAL)]
    assert not journal_free and _summary(roots["1"])["views"] == _summary(roots["3"])["views"] > 0
