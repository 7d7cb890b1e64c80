"""``lbrtrack analyze`` prints the plant tables; ``--json`` prints one JSON object only."""

import json

from lbrtrack.cli.main import main


def test_analyze_json(capsys):
    assert main(["analyze", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    poles = data["plant"]["H_free,theta_m"]["poles"]
    assert round(poles[0]["wn"]) == 146
    assert data["params"]["K"] == 18500.0


def test_analyze_bad_params_goes_to_stderr(tmp_path, capsys):
    bad = tmp_path / "p.toml"
    bad.write_text("[joint]\nJc = 1\n")
    assert main(["analyze", "--params", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "missing required key" in captured.err and str(bad) in captured.err
