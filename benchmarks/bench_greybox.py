"""Identification through friction and ripple: model choice, accuracy and speed of the refinement.

The bench joints of :mod:`lbrtrack.testing.greybox_bench` (the paper's A1 with the emulator's
defaults, a heavier joint with strong friction, a lighter one with weak friction, a joint
whose friction has no Stribeck term on either side: link Coulomb 3 N m on a viscous 14 N m
s/rad link, and one whose ripple period is 0.126 rad of motor travel, 6.4x A1's) are simulated
for 40 s at 1 kHz (periodic chirp, weak position loop, the simulator's sensor noise, delay and
quantisation) and identified with :func:`lbrtrack.identification.pipeline.identify_logs`.

Goals: each side's chosen friction model is the true one; Jc, Jl, K within 3 %, bc within
10 %, the link's viscous bl within 25 %, Coulomb levels within 20 % (an absolute 0.1 N m
where the truth is zero), ripple amplitude within 10 % and period within 2 %; a 40 s log
identified in under 30 s. Baseline, measured in the same run on the same logs: the refinement
before model selection (Coulomb + Stribeck with fixed velocities on both sides, the ripple
period from a regression scan refined over +-4 %), started from the same frequency-domain fit;
``ratio`` is the error against the baseline's. The baseline is the package itself at
:data:`BASELINE_REVISION` (the parent of the model selection's first commit): that revision's
``src/`` is exported from the repository's history (``git archive``) into a temporary
directory and ``fit_greybox`` runs there in a subprocess (its PYTHONPATH that old ``src`` and
the environment's site-packages, the editable install's finder left out by ``python -S``),
reading each bench log written in the project's CSV log layout (values exact, see
:func:`write_exact_csv`) and the linear fit's parameters and
delay, answering the fitted parameters as JSON. Without git or that revision (a source tarball)
the baseline column reads ``n/a`` and the bench says why.

Generalisation: ``--unseen 4 [--seed 2026]`` runs the same table on joints the bench was not
tuned on, drawn at random within plausible ranges
(:func:`lbrtrack.testing.greybox_bench.unseen_joints`: the first with a real link Stribeck
effect, the others alternating; three kinds of drive).

``--motor-stribeck-exponent 2`` fits the motor's excess as a Gaussian (as the link's) instead of
the plateau of :data:`lbrtrack.identification.greybox.MOTOR_STRIBECK_EXPONENT`: the refinement as
it was before the plateau (the far-ripple joint's link then takes a Stribeck excess).

Run: ``python benchmarks/bench_greybox.py [--repeats 5] [--joints 0 3 4] [--unseen 4]
[--motor-stribeck-exponent 8]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tarfile
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from lbrtrack.identification.greybox import MOTOR_STRIBECK_EXPONENT, GreyBoxOptions
from lbrtrack.identification.pipeline import IdentificationOptions, identify_logs
from lbrtrack.identification.spectra import LowCoherenceWarning
from lbrtrack.model import JointParams
from lbrtrack.recording import REQUIRED_COLUMNS, Log
from lbrtrack.testing.greybox_bench import BENCH_JOINTS, BenchJoint, bench_log, unseen_joints

#: The baseline's revision: the parent of the model selection's first commit (its
#: ``identification/greybox.py`` is that of the last refinement commit before the selection).
BASELINE_REVISION = "74f433be6d45e002092c6459e4ebba889e67b824"

# Run by the old package (stdin: JSON job; stdout: JSON answer). Only what that revision has.
_WORKER = """
import json, sys, time
from lbrtrack.identification.greybox import fit_greybox
from lbrtrack.model import JointParams
from lbrtrack.recording import read_log

job = json.load(sys.stdin)
log = read_log(job["log"])
t0 = time.perf_counter()
fit = fit_greybox(log, JointParams(**job["params"]), job["delay"])
seconds = time.perf_counter() - t0
estimates = {k: [e.value, e.low, e.high] for k, e in fit.estimates.items()}
json.dump({"estimates": estimates, "seconds": seconds}, sys.stdout)
"""

GOALS = {"Jc": 3.0, "Jl": 3.0, "K": 3.0, "bc": 10.0, "bl": 25.0}
RIPPLE_GOALS = {"ripple_amplitude": 10.0, "ripple_period": 2.0}
BASELINE_MODEL = "viscous+coulomb+stribeck (vs fixed)"


def _err(value: float, truth: float) -> float:
    return 100.0 * abs(value / truth - 1.0)


def _coulomb(value: float, truth: float) -> tuple[float, str, float]:
    """(error, unit, goal): percent of the truth, or N m where the truth is zero."""
    if truth > 0.0:
        return _err(value, truth), "%", 20.0
    return abs(value - truth), "N m", 0.1


def write_exact_csv(path: Path, log: Log) -> None:
    """Write ``log`` in the project's CSV log layout with every value exact (17 digits).

    :func:`lbrtrack.recording.write_log` keeps 12 significant digits; the baseline must fit the
    very numbers the new refinement fits (12 digits move A1's baseline figures in their third
    digit), so the same header, metadata lines and rows are written with round-trip precision.
    """
    names = list(REQUIRED_COLUMNS) + [c for c in log.columns if c not in REQUIRED_COLUMNS]
    header = ",".join(names) + "".join(f"\n# {k} = {v}" for k, v in log.metadata.items())
    data = np.column_stack([log.columns[c] for c in names])
    np.savetxt(path, data, fmt="%.17g", delimiter=",", header=header, comments="")


class BaselineUnavailableError(Exception):
    """The old revision cannot be exported or run here; the message says why."""


class Baseline:
    """The refinement before model selection, run from the repository's history.

    :meth:`fit` refines a log's linear fit with :data:`BASELINE_REVISION`'s ``fit_greybox`` in a
    subprocess and returns ``(estimates, seconds)``: every fitted value by name, and the fit's
    own time, s (the interpreter's start and the CSV read left out).
    """

    def __init__(self, revision: str = BASELINE_REVISION) -> None:
        self.revision = revision
        self.reason: str | None = None
        self._dir = Path(tempfile.mkdtemp(prefix="bench_greybox_baseline_"))
        try:
            self._export()
        except BaselineUnavailableError as exc:
            self.reason = str(exc)

    def _export(self) -> None:
        root = Path(__file__).resolve().parent.parent
        if shutil.which("git") is None:
            raise BaselineUnavailableError("git is not installed")
        try:
            archive = subprocess.run(
                ["git", "-C", str(root), "archive", "--format=tar", self.revision, "src"],
                capture_output=True,
                check=False,
                timeout=120,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BaselineUnavailableError(f"git archive {self.revision[:7]}: {exc}") from exc
        if archive.returncode != 0:
            why = archive.stderr.decode(errors="replace").strip().splitlines()
            raise BaselineUnavailableError(
                f"revision {self.revision[:7]} not in this checkout's history"
                f" ({why[-1] if why else f'git exit {archive.returncode}'})"
            )
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            tar.extractall(self._dir, filter="data")

    def fit(self, log: Log, params: JointParams, delay: int) -> tuple[dict[str, float], float]:
        """The old refinement of ``log`` from ``params``/``delay`` (BaselineUnavailableError)."""
        if self.reason is not None:
            raise BaselineUnavailableError(self.reason)
        path = self._dir / "log.csv"
        write_exact_csv(path, log)
        job = {"log": str(path), "params": dataclasses.asdict(params), "delay": int(delay)}
        site = sysconfig.get_paths()["purelib"]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(self._dir / "src"), site])}
        run = subprocess.run(
            [sys.executable, "-S", "-c", _WORKER],
            input=json.dumps(job),
            capture_output=True,
            text=True,
            env=env,
            check=False,
            timeout=600,
        )
        if run.returncode != 0:
            last = run.stderr.strip().splitlines()
            self.reason = (
                f"revision {self.revision[:7]}'s fit_greybox failed"
                f" ({last[-1] if last else f'exit {run.returncode}'})"
            )
            raise BaselineUnavailableError(self.reason)
        answer = json.loads(run.stdout)
        return {k: v[0] for k, v in answer["estimates"].items()}, float(answer["seconds"])

    def close(self) -> None:
        shutil.rmtree(self._dir, ignore_errors=True)


def fmt(v: object) -> str:
    return f"{v:.3g}" if isinstance(v, float) and math.isfinite(v) else str(v)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="chirp periods of 8 s (5: 40 s)")
    parser.add_argument(
        "--joints", type=int, nargs="+", default=list(range(len(BENCH_JOINTS))), help="indices"
    )
    parser.add_argument(
        "--unseen",
        type=int,
        default=0,
        help="instead of the bench joints, this many joints drawn at random (unseen_joints)",
    )
    parser.add_argument("--seed", type=int, default=2026, help="seed of the --unseen joints")
    parser.add_argument(
        "--motor-stribeck-exponent",
        type=float,
        default=MOTOR_STRIBECK_EXPONENT,
        help="p of the motor's excess Fx exp(-|w/vs|^p) (2: the Gaussian the link keeps)",
    )
    args = parser.parse_args()
    if args.unseen < 0 or args.repeats < 2:
        parser.error("--unseen must be >= 0 and --repeats >= 2")
    baseline = Baseline()
    try:
        report(args, baseline)
    finally:
        baseline.close()


def report(args: argparse.Namespace, baseline: Baseline) -> None:
    """Fit every chosen bench joint, new refinement and baseline, and print the table."""
    rows = []
    options = IdentificationOptions(
        greybox_options=GreyBoxOptions(motor_stribeck_exponent=args.motor_stribeck_exponent)
    )
    times, base_times = [], []
    met = total = 0
    joints: tuple[BenchJoint, ...] = (
        unseen_joints(args.unseen, args.seed)
        if args.unseen
        else tuple(BENCH_JOINTS[i] for i in args.joints)
    )
    for joint in joints:
        log = bench_log(joint, repeats=args.repeats)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LowCoherenceWarning)
            t0 = time.perf_counter()
            linear = identify_logs(log, options=IdentificationOptions(greybox=False))
            t1 = time.perf_counter()
            b: dict[str, float] | None = None
            try:
                b, seconds = baseline.fit(log, linear.fit.params, linear.fit.delay)
                base_times.append(t1 - t0 + seconds)
            except BaselineUnavailableError:
                pass
            t1 = time.perf_counter()
            result = identify_logs(log, options=options)
            t2 = time.perf_counter()
        times.append(t2 - t1)
        truth = joint.truth()
        gb = result.greybox
        e = gb.estimates

        def versus(got: float, ref: float | None) -> tuple[object, object]:
            return ("n/a", "n/a") if ref is None else (ref, got / ref)

        for side, true_model, chosen in zip(
            ("motor", "link"), joint.models(), (gb.motor_model, gb.link_model), strict=True
        ):
            ok = chosen is true_model
            met, total = met + ok, total + 1
            rows.append(
                (
                    joint.name,
                    f"{side} friction model",
                    true_model.value,
                    chosen.value + ("" if ok else "  MISSED"),
                    "n/a" if b is None else BASELINE_MODEL,
                    "",
                )
            )
        for key, goal in GOALS.items():
            got = _err(e[key].value, truth[key])
            ref = None if b is None else _err(b[key], truth[key])
            met, total = met + (got <= goal), total + 1
            rows.append((joint.name, f"{key} error %", f"<= {goal:g}", got, *versus(got, ref)))
        for key in ("motor_coulomb", "link_coulomb"):
            got, unit, goal = _coulomb(e[key].value, truth[key])
            ref = None if b is None else _coulomb(b[key], truth[key])[0]
            met, total = met + (got <= goal), total + 1
            rows.append((joint.name, f"{key} error {unit}", f"<= {goal:g}", got, *versus(got, ref)))
        for key, goal in RIPPLE_GOALS.items():
            got = _err(e[key].value, truth[key])
            ref = None if b is None else _err(b[key], truth[key])
            met, total = met + (got <= goal), total + 1
            rows.append((joint.name, f"{key} error %", f"<= {goal:g}", got, *versus(got, ref)))
        if gb.selection is not None and gb.selection.runner_up is not None:
            r = gb.selection.runner_up
            rows.append(
                (
                    joint.name,
                    "runner-up (BIC margin)",
                    "-",
                    f"{r.motor.value}/{r.link.value} {r.bic - gb.selection.chosen.bic:+.0f}"
                    + ("" if r.supported else " (unsupported)"),
                    "",
                    "",
                )
            )
    print(f"{'joint':42} {'figure':24} {'goal':>24} {'measured':>28} {'baseline':>10} {'ratio':>7}")
    for name, figure, goal, got, ref, ratio in rows:
        print(f"{name:42} {figure:24} {goal:>24} {fmt(got):>28} {fmt(ref):>10} {fmt(ratio):>7}")
    median = statistics.median(times)
    print(f"\ngoals met: {met}/{total}")
    line = (
        f"identify a {args.repeats * 8} s log: median {median:.1f} s (worst {max(times):.1f} s),"
        " goal < 30 s; baseline (linear fit + old refinement) "
    )
    if len(base_times) == len(times):
        base = statistics.median(base_times)
        line += f"{base:.1f} s (ratio {median / base:.2f})"
    else:
        line += "n/a"
    print(line)
    if baseline.reason is not None:
        print(f"baseline n/a: {baseline.reason}")
    if hasattr(os, "getloadavg"):
        one, five, fifteen = os.getloadavg()
        print(f"load average at the end (1/5/15 min): {one:.1f} / {five:.1f} / {fifteen:.1f}")


if __name__ == "__main__":
    main()
