"""No function in ``src/lbrtrack`` over 150 lines or 12 parameters (``self``/``cls`` not
counted, ``*args`` and ``**kwargs`` one each), read with :mod:`ast`.

:data:`KNOWN` lists the functions over a limit when this test was written that belong to
other parts of the project than the session loop (their measured size beside each); a new
one fails, and so does a listed one that has shrunk below the limits (remove it from the list)
or grown.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
MAX_LINES = 150
MAX_PARAMETERS = 12

#: ``module:function`` -> (lines, parameters) of the functions still over a limit.
KNOWN: dict[str, tuple[int, int]] = {}


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = node.args
    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    count = len(names) - (1 if names and names[0] in ("self", "cls") else 0)
    return count + (a.vararg is not None) + (a.kwarg is not None)


def sizes(src: Path = SRC) -> dict[str, tuple[int, int]]:
    """``module:function`` -> (lines, parameters) of every function over a limit."""
    over: dict[str, tuple[int, int]] = {}
    for path in sorted((src / "lbrtrack").rglob("*.py")):
        module = ".".join(path.relative_to(src).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                params = _parameters(node)
                if lines > MAX_LINES or params > MAX_PARAMETERS:
                    over[f"{module}:{node.name}"] = (lines, params)
    return over


def test_no_function_over_150_lines_or_12_parameters() -> None:
    over = sizes()
    new = {k: v for k, v in over.items() if k not in KNOWN}
    assert new == {}, f"functions over {MAX_LINES} lines or {MAX_PARAMETERS} parameters: {new}"
    grown = {k: v for k, v in over.items() if k in KNOWN and v > KNOWN[k]}
    assert grown == {}, f"listed functions grew: {grown}"
    fixed = sorted(set(KNOWN) - set(over))
    assert fixed == [], f"within the limits now, remove from KNOWN: {fixed}"


def test_the_walker_counts_lines_and_parameters(tmp_path: Path) -> None:
    pkg = tmp_path / "lbrtrack"
    pkg.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(150))
    (pkg / "m.py").write_text(
        f"def long():\n{body}\n\n\ndef wide(a, b, c, d, e, f, g, h, i, j, k, *l, m, **n):\n"
        "    pass\n\n\nclass C:\n    def ok(self, a, b, c, d, e, f, g, h, i, j, k, l):\n"
        "        pass\n"
    )
    assert sizes(tmp_path) == {"lbrtrack.m:long": (151, 0), "lbrtrack.m:wide": (2, 14)}
