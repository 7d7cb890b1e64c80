"""Start-up cost of the command line and of the real-time modules.

    python benchmarks/bench_imports.py            # 7 runs per figure (~1 min)
    python benchmarks/bench_imports.py --runs 15

Each figure is the median wall time of a fresh interpreter doing one thing (``lbrtrack --help``,
``import lbrtrack.live``, ...), against the baseline ``python -c pass`` measured in the same run
(ratio column), so a loaded machine shows up in the baseline too. The last column lists which of
numpy, scipy, python-control and matplotlib the process had loaded. Goal: ``lbrtrack --help``
under 0.5 s; the real-time modules load neither python-control nor matplotlib (the test
``tests/test_imports.py`` checks the modules, not the time).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

HEAVY = ("numpy", "scipy", "control", "matplotlib")

_REPORT = (
    "import json, sys\n"
    f"heavy = set({HEAVY!r})\n"
    "loaded = {n.split('.')[0] for n in sys.modules} & heavy\n"
    "print(json.dumps(sorted(loaded)), file=sys.stderr)\n"
)


def _cli(argv: list[str]) -> str:
    return (
        "import contextlib, io\n"
        "from lbrtrack.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        main({argv!r})\n"
        "    except SystemExit:\n"
        "        pass\n"
    )


#: (figure, program, goal in s or None).
FIGURES: tuple[tuple[str, str, float | None], ...] = (
    ("python -c pass (baseline)", "pass\n", None),
    ("import numpy", "import numpy\n", None),
    ("lbrtrack --help", _cli(["--help"]), 0.5),
    ("lbrtrack run --help", _cli(["run", "--help"]), None),
    ("lbrtrack track --help", _cli(["track", "--help"]), None),
    ("import lbrtrack.fri.client", "import lbrtrack.fri.client\n", None),
    ("import lbrtrack.live", "import lbrtrack.live\n", None),
    ("import lbrtrack.emulator", "import lbrtrack.emulator\n", None),
    ("import lbrtrack.control.analysis", "import lbrtrack.control.analysis\n", None),
    ("import control (python-control)", "import control\n", None),
)


def measure(program: str, runs: int) -> tuple[float, list[str]]:
    """Median wall time (s) of ``python -c program`` over ``runs`` runs, and the heavy modules."""
    times = []
    loaded: list[str] = []
    for _ in range(runs):
        t0 = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", program + _REPORT], capture_output=True, text=True, check=True
        )
        times.append(time.perf_counter() - t0)
        loaded = json.loads(done.stderr.strip().splitlines()[-1])
    return statistics.median(times), loaded


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="runs per figure (median), default 7")
    args = parser.parse_args()
    rows = [(name, *measure(program, args.runs), goal) for name, program, goal in FIGURES]
    baseline = rows[0][1]
    print(f"{'figure':34s} {'median':>9s} {'goal':>8s} {'x pass':>7s}  loaded")
    for name, median, loaded, goal in rows:
        goal_text = f"< {goal:.1f} s" if goal is not None else "-"
        flag = "" if goal is None else ("  ok" if median < goal else "  MISSED")
        print(
            f"{name:34s} {median * 1e3:7.0f} ms {goal_text:>8s} {median / baseline:7.1f}  "
            f"{','.join(loaded) or '-'}{flag}"
        )


if __name__ == "__main__":
    main()
