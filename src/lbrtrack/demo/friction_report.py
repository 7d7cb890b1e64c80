"""The demo report's friction and ripple section: what the time-domain refinement found beside
what the emulated A1 has (:mod:`lbrtrack.identification.greybox`).

The emulator's values are given in the identified model's terms (the grey-box module and
:mod:`lbrtrack.testing.greybox_bench` define them): the link's viscous slope and Coulomb level
of :class:`~lbrtrack.simulation.LinkFrictionSettings`, the motor's Coulomb level left outside
the internal compensation ``(coulomb - compensation) / (1 + Kp)``, its excess near standstill
(where the compensation's deadzone leaves the static level) and the ripple amplitude
``amplitude / (1 + Kp)``, all referred to ``tau_d``.
"""

from __future__ import annotations

from typing import Any

from lbrtrack.demo.report import Section, Table

__all__ = ["emulated_truth", "friction_section"]


def emulated_truth(sim_config: Any) -> dict[str, float]:
    """The emulated joint's friction and ripple in the identified model's terms (SI units)."""
    ni = sim_config.nonideal
    scale = 1.0 + sim_config.Kp
    lf, mf, rp = ni.link_friction, ni.motor_friction, ni.ripple
    return {
        "bl": lf.viscous if lf.enabled else sim_config.params.bl,
        "link_coulomb": lf.coulomb if lf.enabled else 0.0,
        "link_stribeck": (lf.static - lf.coulomb) if lf.enabled else 0.0,
        "motor_coulomb": max(mf.coulomb - mf.compensation, 0.0) / scale if mf.enabled else 0.0,
        # near standstill the compensation is off (deadzone): the excess reaches the static level
        "motor_stribeck": (mf.static - max(mf.coulomb - mf.compensation, 0.0)) / scale
        if mf.enabled
        else 0.0,
        "ripple_amplitude": rp.amplitude / scale if rp.enabled else 0.0,
        "ripple_period": rp.period,
        "ripple_phase": rp.phase,
    }


_ROWS = (
    ("bl", "link viscous bl", "N m s/rad"),
    ("link_coulomb", "link Coulomb", "N m"),
    ("link_stribeck", "link Stribeck excess", "N m"),
    ("motor_coulomb", "motor Coulomb (tau_d)", "N m"),
    ("motor_stribeck", "motor Stribeck excess (tau_d)", "N m"),
    ("ripple_amplitude", "ripple amplitude (tau_d)", "N m"),
    ("ripple_period", "ripple period", "rad (motor)"),
    ("ripple_phase", "ripple phase", "rad"),
)


def friction_section(identification: Any, sim_config: Any) -> Section | None:
    """The section, or None when the identification ran without the refinement."""
    gb = getattr(identification, "greybox", None)
    if gb is None:
        return None
    truth = emulated_truth(sim_config)
    rows = []
    for key, label, unit in _ROWS:
        est = gb.estimates[key]
        ref = truth[key]
        err = 100.0 * (est.value / ref - 1.0) if ref else float("nan")
        rows.append([label, unit, ref, est.value, est.low, est.high, err])
    linear = identification.linear.estimates["bl"].value if identification.linear else None
    nl = identification.nonlinearity
    verdict = nl.warning() if nl is not None and nl.warning() else "no friction dominance found"
    text = (
        "The linear fit is refined in the time domain: the Table I joint with motor- and"
        " link-side Coulomb/Stribeck friction, position-periodic ripple and the sensor delay is"
        " simulated on the logged tau_d and fitted to the measured theta_m and tau_J"
        f" ({gb.segments} segments). The linear (frequency-domain) fit alone gave bl ="
        f" {linear:.3g} N m s/rad. Nonlinearity check: {verdict}."
    )
    table = Table(
        "Friction and ripple: emulated vs identified",
        ["quantity", "unit", "emulated", "identified", "95% low", "95% high", "err %"],
        rows,
        f"Friction models chosen on held-back segments: motor {gb.motor_model.value}, link"
        f" {gb.link_model.value} (Stribeck velocities fitted when chosen); the emulator's motor"
        " friction sticks (a Karnopp model) where the fitted one is smooth.",
    )
    return Section("Friction and ripple (time-domain refinement)", text, [table])
