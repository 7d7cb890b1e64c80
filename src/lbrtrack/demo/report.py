"""The demo's HTML report: a self-contained ``index.html`` beside its PNG figures."""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Table:
    """A table of figures: ``columns`` headers, ``rows`` of numbers or text."""

    title: str
    columns: Sequence[str]
    rows: Sequence[Sequence[object]]
    note: str = ""


@dataclass(frozen=True)
class Figure:
    """A PNG in the report folder (``filename`` relative to it) with its caption."""

    title: str
    filename: str
    caption: str = ""


@dataclass(frozen=True)
class Section:
    """One heading with a paragraph, tables and figures."""

    title: str
    text: str = ""
    tables: Sequence[Table] = field(default_factory=tuple)
    figures: Sequence[Figure] = field(default_factory=tuple)


def format_value(value: object) -> str:
    """Numbers to 4 significant digits (``-`` for NaN/None), everything else as text."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        return f"{value:.4g}"
    return str(value)


def _table_html(table: Table) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(format_value(v))}</td>" for v in row) + "</tr>"
        for row in table.rows
    )
    note = f"<p class='note'>{html.escape(table.note)}</p>" if table.note else ""
    return f"<h3>{html.escape(table.title)}</h3><table><tr>{head}</tr>{body}</table>{note}"


def _figure_html(fig: Figure) -> str:
    cap = html.escape(fig.caption)
    return (
        f"<figure><img src='{html.escape(fig.filename)}' alt='{html.escape(fig.title)}'>"
        f"<figcaption><b>{html.escape(fig.title)}.</b> {cap}</figcaption></figure>"
    )


_STYLE = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td:first-child { text-align: left; }
figure { margin: 1em 0; } img { max-width: 100%; border: 1px solid #ddd; }
.note, figcaption { color: #555; font-size: 0.9em; }
"""


def write_report(out_dir: str | Path, title: str, intro: str, sections: Sequence[Section]) -> Path:
    """Write ``out_dir/index.html``; figures must already be in ``out_dir``. Returns the path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1><p>{html.escape(intro)}</p>",
    ]
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec.title)}</h2>")
        if sec.text:
            parts.append(f"<p>{html.escape(sec.text)}</p>")
        parts.extend(_table_html(t) for t in sec.tables)
        for fig in sec.figures:
            if not (out / fig.filename).is_file():
                raise FileNotFoundError(f"report figure {fig.filename!r} is missing in {out}")
            parts.append(_figure_html(fig))
    parts.append("</body></html>")
    path = out / "index.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
