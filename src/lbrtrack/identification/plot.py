"""A Fig. 7 style figure: measured and fitted Bode plots and pole-zero maps per environment."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lbrtrack.identification.pipeline import Identification
from lbrtrack.identification.response import zoh_response
from lbrtrack.identification.spectra import ResponseSet
from lbrtrack.model import plant_tf


def _bode(ax_mag, ax_phase, rs: ResponseSet, params, env: str, delay: int) -> None:
    for fr, row, label in ((rs.theta, 0, "theta_m/tau_d"), (rs.tau, 1, "tau_J/tau_d")):
        f = np.geomspace(fr.f_hz[0], fr.f_hz[-1], 400)
        model = zoh_response(params, f, rs.dt, env, delay)[row]
        ax_mag.semilogx(fr.f_hz, 20 * np.log10(np.abs(fr.H)), ".", ms=2, label=f"{label} measured")
        ax_mag.semilogx(f, 20 * np.log10(np.abs(model)), "-", lw=1, label=f"{label} fit")
        # the model's phase unwrapped; each measured bin drawn on the model's branch
        phase = np.unwrap(np.angle(model))
        at_bins = np.interp(fr.f_hz, f, phase)
        measured = at_bins + np.angle(fr.H * np.exp(-1j * at_bins))
        ax_phase.semilogx(fr.f_hz, np.degrees(measured), ".", ms=2)
        ax_phase.semilogx(f, np.degrees(phase), "-", lw=1)
    ax_mag.set_ylabel("magnitude, dB")
    ax_mag.set_title(f"{env}: measured (dots) and fitted (lines)")
    ax_mag.legend(fontsize=6)
    ax_phase.set_ylabel("phase, deg")
    ax_phase.set_xlabel("frequency, Hz")


def _pzmap(ax, params, env: str) -> None:
    tf = plant_tf(params, "theta_m", env)
    p, z = tf.poles(), tf.zeros()
    ax.plot(p.real, p.imag, "x", label="poles")
    ax.plot(z.real, z.imag, "o", mfc="none", label="zeros")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.set_xlabel("Re, rad/s")
    ax.set_ylabel("Im, rad/s")
    ax.set_title(f"H_{env},theta poles/zeros")
    ax.legend(fontsize=6)


def plot_identification(result: Identification, path: str | Path) -> None:
    """Write the figure (PNG/PDF by extension): one row per environment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [("free", result.free)] + ([("fixed", result.fixed)] if result.fixed else [])
    fig, axes = plt.subplots(len(rows), 3, figsize=(13, 4 * len(rows)), squeeze=False)
    for i, (env, rs) in enumerate(rows):
        _bode(axes[i, 0], axes[i, 1], rs, result.params, env, result.fit.delay)
        axes[i, 1].set_title("phase")
        _pzmap(axes[i, 2], result.params, env)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
