"""A run at a glance: one figure of a CSV or MCAP log (``lbrtrack plot --log FILE -o FIG``).

Panels (each drawn when the log has its columns; robot time ``t`` in s on every x axis):

1. A1 link position: desired ``theta_l_des``, eq. 3 estimate ``theta_l_est``, the emulator's
   truth ``theta_l_true`` and the motor position ``theta_m`` (rad);
2. A1 link error ``theta_l_des - theta_l_est`` and ``- theta_l_true`` (mrad);
3. A1 torques: commanded ``tau_d`` and measured ``tau_J`` (N m); A2..A7's measured torques
   thin when logged;
4. session: FRI session state (0 IDLE .. 4 COMMANDING_ACTIVE), connection quality (0 POOR ..
   3 EXCELLENT), commanding flag and target status code (``target_codes`` of the log);

Drop-outs (shaded red on every panel): after the first commanding row, rows not commanding
(``active`` 0) and time steps over 1.5 sampling periods (missed cycles). The title gives the
log's source, controller and date. matplotlib is imported inside :func:`plot_log`.

:func:`figure_format`, :func:`pyplot` and :func:`save_figure` are the figure-file steps every
figure command shares (``plot --log`` here, the Fig. 7 figure of ``lbrtrack plot``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.recording.log import Log

__all__ = ["FIGURE_FORMATS", "dropouts", "figure_format", "plot_log", "pyplot", "save_figure"]

#: Figure formats by file suffix.
FIGURE_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def figure_format(path: Path) -> str:
    """The figure format of ``path`` from its suffix (:data:`FIGURE_FORMATS`), or
    :class:`~lbrtrack.errors.ParameterError` naming the file and the formats known.

    Parameters
    ----------
    path : Path
        The figure file (``--output``).
    """
    fmt = FIGURE_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ParameterError(
            f"--output {path}: unknown figure format {path.suffix!r}; use one of"
            f" {', '.join(sorted(FIGURE_FORMATS))}"
        )
    return fmt


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (imported here, on demand)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path, fmt: str) -> None:
    """Write ``fig`` to ``path`` in ``fmt`` (110 dpi) and close it; a file that cannot be
    written is a :class:`~lbrtrack.errors.ParameterError` naming it and why.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (closed afterwards, written or not).
    path : Path
        The figure file.
    fmt : str
        Its format (:func:`figure_format`).
    """
    plt = pyplot()
    try:
        fig.savefig(path, format=fmt, dpi=110)
    except OSError as exc:
        raise ParameterError(f"--output {path}: cannot write figure ({exc.strerror})") from exc
    finally:
        plt.close(fig)


def dropouts(log: Log) -> list[tuple[float, float]]:
    """Intervals ``(t0, t1)`` s of the log's drop-outs (module docstring), merged, in order."""
    t = log.t
    dt = log.dt
    bad = np.zeros(len(t), dtype=bool)
    gaps = np.flatnonzero(np.diff(t) > 1.5 * dt) + 1
    bad[gaps] = True
    if "active" in log.columns:
        active = log.columns["active"] > 0.5
        if active.any():
            start = int(np.argmax(active))
            bad[start:] |= ~active[start:]
    out: list[tuple[float, float]] = []
    for i in np.flatnonzero(bad):
        t0 = float(t[i - 1]) if i > 0 else float(t[i])
        t1 = float(t[i])
        if out and t0 <= out[-1][1] + 1.5 * dt:
            out[-1] = (out[-1][0], t1)
        else:
            out.append((t0, t1))
    return out


def plot_log(log: Log, path: str | Path) -> dict[str, Any]:
    """Write the figure of ``log`` to ``path`` (``.png``, ``.svg`` or ``.pdf``); return what was
    drawn: ``output``, ``format``, ``panels``, ``rows``, ``duration_s``, ``dropouts``."""
    path = Path(path)
    fmt = figure_format(path)
    plt = pyplot()
    c, t = log.columns, log.t
    panels: list[str] = ["A1 link position"]
    if "theta_l_des" in c and ("theta_l_est" in c or "theta_l_true" in c):
        panels.append("A1 link error")
    panels.append("torques")
    session = [k for k in ("state", "quality", "active", "target") if k in c]
    if session:
        panels.append("session")
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(10.0, 2.4 * len(panels)), sharex=True, squeeze=False
    )
    ax_of = dict(zip(panels, axes[:, 0], strict=True))
    ax = ax_of["A1 link position"]
    for name, label, style in (
        ("theta_l_des", "desired", "k-"),
        ("theta_l_est", "estimate (eq. 3)", "C0-"),
        ("theta_l_true", "true (emulator)", "C2--"),
        ("theta_m", "motor theta_m", "C1:"),
    ):
        if name in c:
            ax.plot(t, c[name], style, lw=1.0, label=label)
    ax.set_ylabel("rad")
    if "A1 link error" in ax_of:
        ax = ax_of["A1 link error"]
        for name, label in (("theta_l_est", "des - estimate"), ("theta_l_true", "des - true")):
            if name in c:
                ax.plot(t, 1e3 * (c["theta_l_des"] - c[name]), lw=1.0, label=label)
        ax.set_ylabel("mrad")
    ax = ax_of["torques"]
    for j in range(2, 8):
        if f"tau_J_A{j}" in c:
            ax.plot(t, c[f"tau_J_A{j}"], lw=0.5, alpha=0.5, label=f"tau_J A{j}")
    ax.plot(t, c["tau_d"], "k-", lw=1.0, label="tau_d A1 (commanded)")
    ax.plot(t, c["tau_J"], "C3-", lw=0.8, label="tau_J A1 (measured)")
    ax.set_ylabel("N m")
    if session:
        ax = ax_of["session"]
        for name in session:
            ax.step(t, c[name], where="post", lw=1.0, label=name)
        ax.set_ylabel("code")
    spans = dropouts(log)
    for a in axes[:, 0]:
        for t0, t1 in spans:
            a.axvspan(t0, max(t1, t0 + log.dt), color="red", alpha=0.2, lw=0)
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=7, ncol=4)
    for name, a in ax_of.items():
        a.set_title(name, fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("robot time t (s)")
    m = log.metadata
    fig.suptitle(
        f"{Path(log.source).name}: {m.get('source', 'log')}, controller"
        f" {m.get('controller', '-')}, {m.get('date', 'date unknown')};"
        f" {len(spans)} drop-out(s) shaded",
        fontsize=10,
    )
    fig.tight_layout()
    save_figure(fig, path, fmt)
    return {
        "output": str(path),
        "format": fmt,
        "panels": panels,
        "rows": len(log),
        "duration_s": float(t[-1] - t[0]),
        "dropouts": [[a, b] for a, b in spans],
    }
