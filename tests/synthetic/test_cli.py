from typer.testing import CliRunner

from splatscan.cli import _load_commands
from splatscan.cli.app import app


def test_synth_command(tmp_path):
    _load_commands()
    out = tmp_path / "scan"
    res = CliRunner().invoke(app, ["synth", "--preset", "corridor", "--size", "tiny", "--seed", "5",
                                   "--noise", "harsh", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "miss rate" in res.output and "objects per class" in res.output
    assert (out / "contact_sheet.png").is_file() and (out / "synth_summary.json").is_file()
    res = CliRunner().invoke(app, ["synth", "--size", "huge", "--out", str(tmp_path / "x")])
    assert res.exit_code != 0
