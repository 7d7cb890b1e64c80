"""The HTML report escapes text, formats numbers and refuses missing figures."""

import pytest

from lbrtrack.demo.report import Figure, Section, Table, format_value, write_report


def test_report_contains_tables_and_figures(tmp_path):
    (tmp_path / "fig.png").write_bytes(b"\x89PNG\r\n")
    table = Table("Errors", ["controller", "max [mm]"], [["fsf <best>", 4.123456], ["pd", None]])
    path = write_report(
        tmp_path, "Demo", "intro", [Section("S", "text", [table], [Figure("F", "fig.png")])]
    )
    text = path.read_text()
    assert "fsf &lt;best&gt;" in text and "4.123" in text and "<img src='fig.png'" in text
    assert format_value(float("nan")) == "-" and format_value(3) == "3"


def test_missing_figure_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope\.png"):
        write_report(tmp_path, "Demo", "", [Section("S", figures=[Figure("F", "nope.png")])])
