"""Helpers shared by the subcommands: JSON output, parameter arguments, error reporting."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from lbrtrack.model.params import PRESETS


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, complex numbers and tuples into JSON-ready values.

    Complex numbers become ``{"re": ..., "im": ...}``; non-finite floats become ``None``
    (JSON has no NaN), so that the output is always strict JSON.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, complex | np.complexfloating):
        return {"re": to_jsonable(float(obj.real)), "im": to_jsonable(float(obj.imag))}
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        value = float(obj)
        return value if math.isfinite(value) else None
    if hasattr(obj, "as_dict"):
        return to_jsonable(obj.as_dict())
    return obj


def emit_json(obj: Any) -> None:
    """Print ``obj`` as one strict JSON object on stdout (the ``--json`` contract)."""
    sys.stdout.write(json.dumps(to_jsonable(obj), allow_nan=False, indent=2) + "\n")


def add_params_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--params PRESET|FILE`` (default: the paper's joint A1)."""
    parser.add_argument(
        "--params",
        default="paper-a1",
        metavar="PRESET|FILE",
        help=f"joint parameters: a preset ({', '.join(sorted(PRESETS))}) or a TOML file"
        " (default: paper-a1)",
    )


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--json``: print one JSON object on stdout and nothing else."""
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object (SI units) and nothing else"
    )
