"""The grey-box identification's test bench: simulated joints with friction and ripple.

Each :class:`BenchJoint` is a simulator configuration (the paper's A1 with the emulator's
defaults, and joints with other parameters and friction levels) and the truth the refinement
must recover, in the model's terms (:mod:`lbrtrack.identification.greybox`):

- ``bl``: the link's viscous slope (``LinkFrictionSettings.viscous`` when link friction is on;
  the joint's ``bl`` is then only the secant the simulator's linear part carries);
- link Coulomb: ``LinkFrictionSettings.coulomb``;
- motor Coulomb referred to ``tau_d``: ``(coulomb - compensation) / (1 + Kp)`` of
  ``MotorFriction`` (what is left outside the internal compensation's deadzone);
- ripple referred to ``tau_d``: ``Ripple.amplitude / (1 + Kp)``, its period and phase;
- the friction model of each side (:meth:`BenchJoint.models`): Stribeck where the friction
  at rest exceeds the moving level (the link's ``static > coulomb``; on the motor also the
  compensation, which is off below its deadzone velocity), else Coulomb where a level is left,
  else viscous only.

:func:`unseen_joints` draws joints the bench was not tuned on (a seed, plausible ranges) for
``bench_greybox.py --unseen``. Used by ``tests/identification/test_greybox.py``,
``tests/identification/test_greybox_selection.py``
and ``benchmarks/bench_greybox.py`` (whose baseline, the refinement before model selection, is
that revision of the package run from the repository's history on the same logs, written as
CSV).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from lbrtrack.model import PAPER_A1, JointParams
from lbrtrack.recording import Log, make_log

__all__ = ["BENCH_JOINTS", "BenchJoint", "bench_log", "unseen_joints"]


@dataclass(frozen=True)
class BenchJoint:
    """One bench joint: its name, parameters and simulator non-idealities (a factory)."""

    name: str
    params: JointParams
    link_coulomb: float | None = None  # None: the simulator's default settings
    link_static: float | None = None
    link_viscous: float | None = None
    motor_coulomb: float | None = None
    motor_static: float | None = None
    motor_compensation: float | None = None
    ripple_amplitude: float | None = None
    ripple_period: float | None = None
    ripple_phase: float | None = None
    chirp_amplitude: float = 30.0

    def config(self):
        """The :class:`lbrtrack.simulation.JointSimConfig` (paper non-idealities + overrides)."""
        from lbrtrack.simulation import JointSimConfig, NonIdealities

        ni = NonIdealities.paper()
        lf, mf, rp = ni.link_friction, ni.motor_friction, ni.ripple
        lf = replace(
            lf,
            **{
                k: v
                for k, v in (
                    ("coulomb", self.link_coulomb),
                    ("static", self.link_static),
                    ("viscous", self.link_viscous),
                )
                if v is not None
            },
        )
        mf = replace(
            mf,
            **{
                k: v
                for k, v in (
                    ("coulomb", self.motor_coulomb),
                    ("static", self.motor_static),
                    ("compensation", self.motor_compensation),
                )
                if v is not None
            },
        )
        rp = replace(
            rp,
            **{
                k: v
                for k, v in (
                    ("amplitude", self.ripple_amplitude),
                    ("period", self.ripple_period),
                    ("phase", self.ripple_phase),
                )
                if v is not None
            },
        )
        ni = replace(ni, link_friction=lf, motor_friction=mf, ripple=rp)
        return JointSimConfig(params=self.params, nonideal=ni)

    def truth(self) -> dict[str, float]:
        """What the refinement should find (module docstring), SI units."""
        cfg = self.config()
        ni = cfg.nonideal
        scale = 1.0 + cfg.Kp
        p = self.params
        return {
            "Jc": p.Jc,
            "bc": p.bc,
            "Jl": p.Jl,
            "bl": ni.link_friction.viscous,
            "K": p.K,
            "link_coulomb": ni.link_friction.coulomb,
            "motor_coulomb": max(ni.motor_friction.coulomb - ni.motor_friction.compensation, 0.0)
            / scale,
            "ripple_amplitude": ni.ripple.amplitude / scale,
            "ripple_period": ni.ripple.period,
            "ripple_phase": ni.ripple.phase,
        }

    def models(self):
        """The true ``(motor, link)`` :class:`~lbrtrack.identification.selection.FrictionModel`."""
        from lbrtrack.identification.selection import FrictionModel

        ni = self.config().nonideal
        lf, mf = ni.link_friction, ni.motor_friction

        def model(enabled: bool, level: float, excess: float) -> FrictionModel:
            if enabled and excess > 1e-9:
                return FrictionModel.STRIBECK
            if enabled and level > 1e-9:
                return FrictionModel.COULOMB
            return FrictionModel.VISCOUS

        motor_level = max(mf.coulomb - mf.compensation, 0.0)
        motor_excess = mf.static - motor_level if mf.compensation > 0 else mf.static - mf.coulomb
        return (
            model(mf.enabled, motor_level, motor_excess),
            model(lf.enabled, lf.coulomb, lf.static - lf.coulomb),
        )


BENCH_JOINTS: tuple[BenchJoint, ...] = (
    BenchJoint("paper-A1 (emulator defaults)", PAPER_A1),
    BenchJoint(
        "heavy, strong friction",
        PAPER_A1.scaled(Jc=1.2, bc=0.8, Jl=1.25, bl=0.75, K=1.15),
        link_coulomb=4.0,
        link_static=5.0,
        link_viscous=10.0,
        motor_coulomb=6.0,
        motor_static=9.0,
        motor_compensation=2.0,
        ripple_amplitude=5.0,
        ripple_period=2.0 * math.pi / 200.0,
        ripple_phase=1.0,
    ),
    BenchJoint(
        "light, weak friction",
        PAPER_A1.scaled(Jc=0.8, bc=1.2, Jl=0.7, bl=1.2, K=0.85),
        link_coulomb=1.0,
        link_static=1.5,
        link_viscous=20.0,
        motor_coulomb=5.0,
        motor_static=8.0,
        motor_compensation=4.0,
        ripple_amplitude=4.0,
        ripple_period=2.0 * math.pi / 480.0,
        ripple_phase=-2.0,
        chirp_amplitude=20.0,
    ),
    BenchJoint(
        "no Stribeck: link Coulomb 3 on viscous 14",
        PAPER_A1.scaled(Jc=1.1, bc=0.9, Jl=0.9, K=1.05),
        link_coulomb=3.0,
        link_static=3.0,
        link_viscous=14.0,
        motor_coulomb=4.0,
        motor_static=4.0,
        motor_compensation=0.0,
    ),
    BenchJoint(
        "ripple period 0.126 rad",
        PAPER_A1.scaled(Jc=0.95, bc=1.1, Jl=1.1, K=0.95),
        link_coulomb=3.0,
        link_static=3.0,
        link_viscous=14.0,
        ripple_amplitude=8.0,
        ripple_period=0.126,
        ripple_phase=0.5,
    ),
)


def unseen_joints(count: int = 4, seed: int = 2026) -> tuple[BenchJoint, ...]:
    """``count`` joints the bench was not tuned on, drawn with ``seed`` (reproducible).

    Each parameter of Table I is the paper's A1 scaled by a factor in 0.75..1.35 (``bl`` is
    the simulator's secant, replaced by the link friction's viscous slope 8..25 N m s/rad); link
    Coulomb 0.5..4 N m, with a Stribeck excess of 1.5..4 N m over it on every other joint
    (the first always: a real Stribeck effect that must be chosen) and none on the others;
    motor Coulomb 2..8 N m under one of three drives: the internal compensation cancelling all
    of it below a break-away peak of 1..4 N m more (the emulator's kind of drive), cancelling
    part of it, or no compensation and no peak (Coulomb only); ripple 3..9 N m (motor side)
    with a period log-uniform in 0.008..0.15 rad of motor travel and any phase.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        scale = {k: float(rng.uniform(0.75, 1.35)) for k in ("Jc", "bc", "Jl", "K")}
        link_coulomb = float(rng.uniform(0.5, 4.0))
        excess = float(rng.uniform(1.5, 4.0)) if i % 2 == 0 else 0.0
        motor_coulomb = float(rng.uniform(2.0, 8.0))
        drive = i % 3
        peak = float(rng.uniform(1.0, 4.0))
        if drive == 0:  # the compensation cancels it all above its deadzone, sticks below
            motor = {"motor_compensation": motor_coulomb, "motor_static": motor_coulomb + peak}
        elif drive == 1:  # partly compensated
            motor = {
                "motor_compensation": float(rng.uniform(0.3, 0.7)) * motor_coulomb,
                "motor_static": motor_coulomb + peak,
            }
        else:  # no compensation, no break-away peak
            motor = {"motor_compensation": 0.0, "motor_static": motor_coulomb}
        period = float(math.exp(rng.uniform(math.log(0.008), math.log(0.15))))
        out.append(
            BenchJoint(
                f"unseen {i} (seed {seed})",
                PAPER_A1.scaled(**scale),
                link_coulomb=link_coulomb,
                link_static=link_coulomb + excess,
                link_viscous=float(rng.uniform(8.0, 25.0)),
                motor_coulomb=motor_coulomb,
                ripple_amplitude=float(rng.uniform(3.0, 9.0)),
                ripple_period=period,
                ripple_phase=float(rng.uniform(-math.pi, math.pi)),
                **motor,
            )
        )
    return tuple(out)


def bench_log(joint: BenchJoint, repeats: int = 5, seed: int = 0, duration: float = 8.0) -> Log:
    """A periodic-chirp log of ``joint`` under the weak position loop (``repeats`` periods)."""
    from lbrtrack.identification.excitation import (
        ChirpSpec,
        SimulatorConnection,
        WeakPositionLoop,
        run_experiment,
    )
    from lbrtrack.simulation import JointSimulator

    cfg = joint.config()
    sim = JointSimulator(cfg, seed=seed)
    sim.reset()
    chirp = ChirpSpec(amplitude=joint.chirp_amplitude, duration=duration, repeats=repeats)
    result = run_experiment(SimulatorConnection(sim), chirp.signal(cfg.dt), loop=WeakPositionLoop())
    if not result.completed:
        raise RuntimeError(f"bench joint {joint.name}: {result.reason}")
    meta = {"environment": "free", "excitation_period": f"{duration:g}"}
    return make_log(result.columns, metadata=meta, source=f"bench {joint.name}")
