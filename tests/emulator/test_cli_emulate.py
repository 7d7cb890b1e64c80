"""``lbrtrack emulate`` end to end (lockstep, ephemeral ports) and its argument checks."""

import json

import pytest

from lbrtrack.cli.main import main
from lbrtrack.testing.reference_client import ReferenceClient, ReferenceClientConfig


def test_emulate_json_reports_a_complete_session(capsys):
    cfg = ReferenceClientConfig(
        port=0, bind_host="127.0.0.1", fri_version="2.7", overlay="torque_sine"
    )
    with ReferenceClient(cfg) as client:
        code = main([
            "emulate", "--port", "0", "--bind", "127.0.0.1",
            "--client", f"127.0.0.1:{client.address[1]}", "--lockstep", "--max-cycles", "400",
            "--fri-version", "2.7", "--command-delay", "10", "--ideal", "--json",
        ])  # fmt: skip
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    st = out["stats"]
    assert st["cycles"] == 400 and st["replies_on_time"] == 400
    assert [t["to"] for t in st["transitions"]] == [
        "MONITORING_WAIT", "MONITORING_READY", "COMMANDING_WAIT", "COMMANDING_ACTIVE", "IDLE"
    ]  # fmt: skip
    assert out["simulated_time_s"] == pytest.approx(0.4)
    assert sum(row["count"] for row in st["response_time"]["distribution"]) == 400


@pytest.mark.parametrize(
    "argv",
    [
        ["--send-period", "3"],
        ["--fri-version", "9.9"],
        ["--port", "0"],  # ephemeral port needs an explicit client port
        ["--client", "127.0.0.1:notaport"],
    ],
)
def test_emulate_rejects_bad_arguments(argv, capsys):
    assert main(["emulate", "--lockstep", "--max-cycles", "1", *argv]) == 2
    assert "error" in capsys.readouterr().err
