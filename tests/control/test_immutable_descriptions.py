"""Frozen descriptions stay frozen: ``object.__setattr__`` only normalises a description while
it is built (``__post_init__`` and the helpers only it calls), never during a run; a run with a
live gain schedule leaves every controller description as built (hash and equality)."""

from __future__ import annotations

import ast
import copy
import math
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from lbrtrack.control.gains import PAPER_FSF_POLES_HZ
from lbrtrack.control.runtime import Reference, make_controller
from lbrtrack.control.runtime.schedule import ArmGainSchedule, JointGainTable, LiveSchedule
from lbrtrack.control.scheduling import GainSchedule
from lbrtrack.model.params import PAPER_A1

SRC = Path(__file__).resolve().parents[2] / "src" / "lbrtrack"


def _is_object_setattr(node: ast.AST) -> bool:
    """``object.__setattr__`` called or taken as a value (``put = object.__setattr__``)."""
    return (
        isinstance(node, ast.Attribute)
        and node.attr == "__setattr__"
        and isinstance(node.value, ast.Name)
        and node.value.id == "object"
    )


def _called_name(node: ast.Call) -> str | None:
    f = node.func
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return f.attr
    return None


def _scan() -> tuple[dict[str, list[str]], dict[str, set[str]], list[str]]:
    """Per function name: where it writes through ``object.__setattr__``; per function name the
    functions that call it; the writes outside any function (module or class level)."""
    writers: dict[str, list[str]] = defaultdict(list)
    callers: dict[str, set[str]] = defaultdict(set)
    loose: list[str] = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        rel = path.relative_to(SRC.parent)
        inside: set[int] = set()
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Call):
                    name = _called_name(node)
                    if name is not None:
                        callers[name].add(fn.name)
                if _is_object_setattr(node):
                    inside.add(id(node))
                    writers[fn.name].append(f"{rel}:{node.lineno}")
        for node in ast.walk(tree):
            if _is_object_setattr(node) and id(node) not in inside:
                loose.append(f"{rel}:{node.lineno}")
    return writers, callers, loose


def test_object_setattr_only_in_post_init_normalisation():
    writers, callers, loose = _scan()
    assert not loose, f"object.__setattr__ outside any function: {loose}"
    assert "__post_init__" in writers  # the scan sees the normalisation it allows
    # the functions only construction reaches: __post_init__ and what only they call
    allowed = {"__post_init__"}
    grew = True
    while grew:
        grew = False
        for name in writers:
            if name in allowed or not callers.get(name):
                continue
            if callers[name] <= allowed:
                allowed.add(name)
                grew = True
    bad = {name: where for name, where in writers.items() if name not in allowed}
    assert not bad, (
        "object.__setattr__ outside __post_init__ normalisation (a frozen description written"
        f" after it was built; put run-time values in the run state): {bad}"
    )


def test_the_schedule_module_writes_no_frozen_object():
    text = (SRC / "control" / "runtime" / "schedule.py").read_text(encoding="utf-8")
    assert "__setattr__" not in text and "copy.copy" not in text


def test_a_scheduled_run_leaves_the_descriptions_as_built():
    """Seven FSF joints, A1 scheduled on a moving M_11: the gains in force move every cycle
    (in the run states), the frozen descriptions hash and compare equal to copies taken
    before the run."""
    sched = GainSchedule.place(PAPER_A1, PAPER_FSF_POLES_HZ, 1.5, 4.5, 33)
    table = JointGainTable.from_schedule(0, sched, ff_inertial=True)
    ctrls = [make_controller("fsf", replace(PAPER_A1, Jl=2.0)) for _ in range(7)]
    before = [(hash(c), copy.deepcopy(c)) for c in ctrls]
    jl = [2.0]
    live = LiveSchedule(
        ArmGainSchedule((table,) + (None,) * 6, ("live",) + ("off",) * 6),
        ctrls,
        lambda q: [jl[0]] + [1.0] * 6,
    )
    states = [c.new_state() for c in ctrls]
    inv_K = [1.0 / PAPER_A1.K] * 7
    ref = Reference()
    seen = set()
    for k in range(500):
        t = k * 1e-3
        jl[0] = 1.6 + 2.8 * k / 500  # M_11 along the run, 1.6 .. 4.4 kg m^2 (the grid 1.5..4.5)
        ref.pos = 0.1 * math.sin(3.0 * t)
        q = [0.1 * math.sin(3.0 * t)] * 7
        live.apply(q, [1.0] * 7, inv_K, states)
        for c, s in zip(ctrls, states, strict=True):
            c.step(s, t, q[0], 1.0, ref)
        seen.add(states[0].Cp)
    assert live.updates == 500 and len(seen) == 500  # the gains in force moved every cycle
    assert live.jl[0] == jl[0] and states[0].jl == jl[0]
    assert states[0].Cp != ctrls[0].Cp and states[1].Cp == ctrls[1].Cp
    for c, (h, copied) in zip(ctrls, before, strict=True):
        assert hash(c) == h and c == copied
