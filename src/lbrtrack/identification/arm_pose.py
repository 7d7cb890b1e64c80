"""What the single-joint identification finds on the coupled arm at a pose: its linear prediction.

On the coupled arm a joint is chirped through FRI while the other six are held by a PD on their
motor positions (:class:`~lbrtrack.identification.excitation.ExcitationController`, ``hold``).
The held joints are not a clamp: each is its own series-elastic joint (Table I: ``Jc, bc, K,
bl``) whose motor the PD holds, and the links are one rigid body (``M(q)``). The Table I fit of
the excited joint then sees one joint whose "link" is the rest of the arm, neither ``M_jj`` (the
other links rigid) nor ``1 / (M^-1)_jj`` (the other links free) but, bin by bin, something in
between: below the held joints' modes they follow the base, above them they move with the
excited link.

This module linearises that system at a pose and fits it with the identification's own fitter
(:func:`lbrtrack.identification.fit.fit_free`), which gives the ``Jl`` the identification should
find there (:func:`predict_pose_identification`):

- continuous plant, per joint ``i`` (states ``theta_m, p`` as in
  :mod:`lbrtrack.model.statespace`, eq. 6)::

      theta_m' = (p + (bc/K) (tau_d - tau_J)) / Jc,   p' = tau_d - tau_J,
      tau_J = K (theta_m - q),   M q'' + bl q' = tau_J           (links: 7 coupled, at rest)

  (gravity is compensated by the robot at the link estimate, the Coriolis terms vanish at rest);
- exact zero-order-hold discretisation at the FRI period, the hold of the other joints closed
  in discrete time as the loop runs it: ``tau_d,i[k] = -Kh_i y_i[k] - Dh_i (y_i[k] - y_i[k-1])
  / dt`` on the measured motor position ``y_i[k] = theta_m,i(t_k - d dt)`` (``d`` whole samples of
  sensor delay);
- the response ``tau_d,j -> (theta_m,j, tau_J,j)`` as the log measures it (the same delay),
  fitted on the identification's bins with its coherence weights (or, before a measurement, on
  the default Welch bins with equal weights).

Units SI: N m, rad, kg m^2, N m/rad, N m s/rad, s, Hz.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1, JointParams

__all__ = [
    "ArmHold",
    "PosePrediction",
    "held_arm_response",
    "hold_spectral_radius",
    "identification_bins",
    "predict_pose_identification",
]

N = 7


@dataclass(frozen=True)
class ArmHold:
    """A PD on each held joint's measured motor position (N m/rad, N m s/rad per joint).

    :meth:`uniform` is one gain pair for every joint; :meth:`scaled` gives each joint's motor the
    same loop (natural frequency ``bandwidth_hz``, damping ratio ``damping_ratio`` on its ``Jc``:
    ``Kh = Jc w^2``, ``Dh = 2 zeta Jc w``), so that the light wrist motors get gains they can
    carry at 1 kHz with a sample of sensor delay.
    """

    stiffness: tuple[float, ...]
    damping: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != N or not all(math.isfinite(x) and x >= 0.0 for x in v):
                raise ParameterError(f"ArmHold: '{name}' needs {N} finite values >= 0, got {v}")
            object.__setattr__(self, name, v)

    @classmethod
    def uniform(cls, stiffness: float, damping: float) -> ArmHold:
        """The same ``(stiffness, damping)`` on every joint."""
        return cls((stiffness,) * N, (damping,) * N)

    @classmethod
    def scaled(
        cls, params: Sequence[JointParams], bandwidth_hz: float, damping_ratio: float = 1.0
    ) -> ArmHold:
        """Each motor held at ``bandwidth_hz`` with ``damping_ratio`` on its own ``Jc``."""
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
            raise ParameterError(f"ArmHold.scaled: bandwidth must be > 0 Hz, got {bandwidth_hz}")
        if not (math.isfinite(damping_ratio) and damping_ratio >= 0.0):
            raise ParameterError(f"ArmHold.scaled: damping ratio must be >= 0, got {damping_ratio}")
        if len(params) != N:
            raise ParameterError(f"ArmHold.scaled: need {N} joint parameter sets")
        w = 2.0 * math.pi * bandwidth_hz
        return cls(
            tuple(p.Jc * w * w for p in params),
            tuple(2.0 * damping_ratio * p.Jc * w for p in params),
        )

    def pair(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(stiffness, damping)`` as :class:`ExcitationController`'s ``hold`` takes it."""
        return self.stiffness, self.damping


def _check(params: Sequence[JointParams], mass_matrix: np.ndarray, joint: int) -> np.ndarray:
    if len(params) != N:
        raise ParameterError(f"coupled arm: need {N} joint parameter sets, got {len(params)}")
    M = np.asarray(mass_matrix, dtype=float)
    if M.shape != (N, N) or not np.all(np.isfinite(M)):
        raise ParameterError(f"coupled arm: mass matrix must be a finite {N}x{N}, got {M.shape}")
    if isinstance(joint, bool) or not isinstance(joint, int) or not 0 <= joint < N:
        raise ParameterError(f"coupled arm: joint must be an index 0..6, got {joint!r}")
    return M


def _closed_loop(
    params: Sequence[JointParams],
    M: np.ndarray,
    joint: int,
    hold: ArmHold | None,
    dt: float,
    delay: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete closed loop ``z[k+1] = Acl z[k] + b tau_d,j[k]`` and the rows of the joint's
    undelayed ``(theta_m, tau_J)``. ``z = [x, h_1 .. h_(d+1)]``, ``h_i = theta_m(t_(k-i))``."""
    from scipy.linalg import expm

    Jc = np.array([p.Jc for p in params])
    bc = np.array([p.bc for p in params])
    K = np.array([p.K for p in params])
    bl = np.array([p.bl for p in params])
    Minv = np.linalg.inv(M)
    eye, zero = np.eye(N), np.zeros((N, N))
    A = np.block(
        [
            [np.diag(-bc / Jc), np.diag(1.0 / Jc), np.diag(bc / Jc), zero],
            [np.diag(-K), zero, np.diag(K), zero],
            [zero, zero, zero, eye],
            [Minv * K, zero, -Minv * K, -Minv * bl],
        ]
    )
    B = np.vstack([np.diag(bc / (K * Jc)), eye, zero, zero])
    if hold is None:  # the held motors locked: their theta_m and p stay at zero
        for i in range(N):
            if i != joint:
                A[[i, N + i], :] = 0.0
                B[[i, N + i], :] = 0.0
        hold = ArmHold.uniform(0.0, 0.0)
    n = 4 * N
    aug = np.zeros((n + N, n + N))
    aug[:n, :n] = A * dt
    aug[:n, n:] = B * dt
    phi = expm(aug)
    Ad, Bd = phi[:n, :n], phi[:n, n:]
    c_theta = np.hstack([eye, zero, zero, zero])
    c_tau = np.hstack([np.diag(K), zero, np.diag(-K), zero])
    hist = delay + 1
    nz = n + hist * N

    def history(i: int) -> np.ndarray:  # theta_m(t_(k-i)) as rows of z
        rows = np.zeros((N, nz))
        if i == 0:
            rows[:, :n] = c_theta
        else:
            rows[:, n + (i - 1) * N : n + i * N] = eye
        return rows

    held = np.diag([0.0 if i == joint else 1.0 for i in range(N)])
    kh, dh = np.diag(hold.stiffness), np.diag(hold.damping)
    now, before = history(delay), history(delay + 1)
    u = held @ (-kh @ now - dh @ (now - before) / dt)
    Acl = np.zeros((nz, nz))
    Acl[:n, :n] = Ad
    Acl[:n, :] += Bd @ u
    Acl[n : n + N, :n] = c_theta
    for i in range(1, hist):
        Acl[n + i * N : n + (i + 1) * N, n + (i - 1) * N : n + i * N] = eye
    b = np.zeros(nz)
    b[:n] = Bd[:, joint]
    rows = np.zeros((2, nz))
    rows[0, :n] = c_theta[joint]
    rows[1, :n] = c_tau[joint]
    return Acl, b, rows


def hold_spectral_radius(
    params: Sequence[JointParams],
    mass_matrix: np.ndarray,
    joint: int,
    hold: ArmHold | None,
    *,
    dt: float = 1e-3,
    delay: int = 1,
) -> float:
    """Largest closed-loop eigenvalue magnitude of the held arm (< 1: the hold is stable).

    The excited joint's own loop is open here (it runs the weak position loop, outside the
    measured response): its free rigid-body motion, the eigenvalues at ``z = 1``, is left out."""
    M = _check(params, mass_matrix, joint)
    Acl, _, _ = _closed_loop(params, M, joint, hold, dt, delay)
    lam = np.linalg.eigvals(Acl)
    return float(np.max(np.abs(lam[np.abs(lam - 1.0) > 1e-6]), initial=0.0))


def held_arm_response(
    params: Sequence[JointParams],
    mass_matrix: np.ndarray,
    joint: int,
    f_hz: np.ndarray,
    hold: ArmHold | None,
    *,
    dt: float = 1e-3,
    delay: int = 1,
) -> np.ndarray:
    """Discrete responses ``tau_d,j -> (theta_m,j rad/N m, tau_J,j N m/N m)``, shape (2, n).

    Args:
        params: the seven joints (``Jc, bc, K, bl``; their ``Jl`` is not used: ``M`` is).
        mass_matrix: ``M(q)`` at the pose, kg m^2.
        joint: the excited joint (0-based).
        f_hz: frequencies, Hz (below the Nyquist frequency).
        hold: the PD on the other joints' measured motor positions; None: their motors locked
            (the limit of an infinitely stiff hold).
        dt: the FRI period, s.
        delay: whole samples of sensor delay (on the hold's input and on the measurement).
    """
    M = _check(params, mass_matrix, joint)
    Acl, b, rows = _closed_loop(params, M, joint, hold, dt, delay)
    z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * dt)
    lhs = z[:, None, None] * np.eye(len(b)) - Acl  # the shift states make Acl defective
    x = np.linalg.solve(lhs, np.broadcast_to(b.astype(complex), (len(z), len(b)))[..., None])
    return np.einsum("fn,on->of", x[..., 0], rows) * z ** (-delay)


def identification_bins(
    band_hz: tuple[float, float] = (0.5, 50.0), f_lo_cycles: float = 2.0
) -> np.ndarray:
    """The Welch bins of :func:`lbrtrack.identification.spectra.estimate_responses` on a band
    (segments of ``f_lo_cycles`` periods of the band's lower edge), Hz."""
    df = band_hz[0] / f_lo_cycles
    k = np.arange(math.ceil(band_hz[0] / df - 1e-9), math.floor(band_hz[1] / df + 1e-9) + 1)
    return k * df


@dataclass(frozen=True)
class PosePrediction:
    """The linear prediction of one joint's identification at one pose (SI units).

    Attributes:
        joint: 0-based joint.
        jl_expected: the Table I fit's ``Jl`` of the predicted response, kg m^2.
        m_ii: ``M(q)[j, j]``: the link inertia with every other link rigid, kg m^2.
        jl_others_free: ``1 / (M(q)^-1)[j, j]``: with every other link free, kg m^2.
        params: the whole predicted fit (``Jc, bc, Jl, bl, K``).
        spectral_radius: of the held arm's discrete loop (< 1: stable hold).
    """

    joint: int
    jl_expected: float
    m_ii: float
    jl_others_free: float
    params: JointParams
    spectral_radius: float

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def as_dict(self) -> dict[str, float | bool]:
        return {
            "Jl_expected": self.jl_expected,
            "M_ii": self.m_ii,
            "Jl_others_free": self.jl_others_free,
            "K_expected": self.params.K,
            "hold_spectral_radius": self.spectral_radius,
            "hold_stable": self.stable,
        }


def predict_pose_identification(
    params: Sequence[JointParams],
    mass_matrix: np.ndarray,
    joint: int,
    hold: ArmHold | None,
    *,
    measured: Any = None,
    dt: float = 1e-3,
    delay: int = 1,
    start: JointParams | None = None,
) -> PosePrediction:
    """Fit Table I to :func:`held_arm_response` with the identification's fitter (module doc).

    The single-joint model does not fit the held arm's response (it has the other joints'
    modes too), so the fitted ``Jl`` depends on which bins are fitted and how they are weighed:
    with ``measured`` (the identification's :class:`~lbrtrack.identification.spectra.
    ResponseSet`) the predicted responses are fitted on its bins with its coherence weights,
    as the identification fitted the measured ones; without, on :func:`identification_bins`
    with equal weights (a prediction before any measurement).

    Args:
        measured: the measured responses whose bins and coherence to use, or None.
        start: the fit's start (default the identification's, the paper's A1).
        params, mass_matrix, joint, hold, dt, delay: as :func:`held_arm_response`.
    """
    from lbrtrack.identification.fit import fit_free
    from lbrtrack.identification.spectra import FrequencyResponse, ResponseSet

    M = _check(params, mass_matrix, joint)
    parts = []
    for row, output in enumerate(("theta_m", "tau_J")):
        if measured is None:
            f = identification_bins()
            weight = np.ones_like(f)
        else:
            fr = measured.theta if row == 0 else measured.tau
            f, weight = np.asarray(fr.f_hz, dtype=float), np.asarray(fr.coherence, dtype=float)
        H = held_arm_response(params, M, joint, f, hold, dt=dt, delay=delay)[row]
        parts.append(FrequencyResponse(output, f, H, weight, 1, np.array([])))
    responses = ResponseSet(
        theta=parts[0],
        tau=parts[1],
        dt=dt,
        band_hz=(float(parts[0].f_hz[0]), float(parts[0].f_hz[-1])),
        reference="tau_exc",
        source=f"prediction A{joint + 1}",
        window="boxcar" if measured is None else measured.window,
        environment="free",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_free(responses, start or PAPER_A1)
    return PosePrediction(
        joint=joint,
        jl_expected=float(fit.params.Jl),
        m_ii=float(M[joint, joint]),
        jl_others_free=float(1.0 / np.linalg.inv(M)[joint, joint]),
        params=fit.params,
        spectral_radius=hold_spectral_radius(params, M, joint, hold, dt=dt, delay=delay),
    )
