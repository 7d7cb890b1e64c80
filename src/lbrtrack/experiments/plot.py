"""Fig. 8: link error, motor velocity and commanded torque of each controller."""

from __future__ import annotations

from pathlib import Path

from lbrtrack.experiments.runner import TrackingResult


def plot_fig8(result: TrackingResult, path: str | Path) -> Path:
    """Write Fig. 8 (one column per controller; rows: link error in mrad measured by the external
    tracker, motor velocity with its desired value in rad/s, commanded torque in N m)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(result.runs)
    fig, axes = plt.subplots(3, n, figsize=(3.2 * n, 7.0), sharex=True, squeeze=False)
    for j, run in enumerate(result.runs):
        ax_e, ax_v, ax_t = axes[0, j], axes[1, j], axes[2, j]
        ax_e.plot(run.t_frames, 1e3 * run.error_frames, lw=0.8)
        ax_e.set_title(run.name)
        ax_v.plot(run.t, run.omega_m_des, lw=0.8, color="0.6", label="desired")
        ax_v.plot(run.t, run.omega_m, lw=0.8, label="motor")
        ax_t.plot(run.t, run.tau_d, lw=0.8)
        ax_t.set_xlabel("t [s]")
        for ax in (ax_e, ax_v, ax_t):
            ax.grid(True, lw=0.3)
        if j == 0:
            ax_e.set_ylabel("link error [mrad]")
            ax_v.set_ylabel("motor velocity [rad/s]")
            ax_t.set_ylabel("tau_d [N m]")
            ax_v.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
