"""What a live tracking run does: :class:`RunSettings` (one validated, frozen input object).

``run_session(RunSettings(...))`` (:mod:`lbrtrack.live.session`) takes everything a run needs
except the two callbacks (status line, per-cycle hook); :class:`TargetSettings` describes a live
target pipeline (``track``).

A2-A7 (they hold still while A1 tracks, but their gains are placed on their parameters) come
from ``other_params``: six :class:`~lbrtrack.model.params.JointParams`, a named arm preset
(``"iiwa14-a2a7"``, ``src/lbrtrack/presets/iiwa14-a2a7.toml`` with its provenance) or an arm
parameter file (:func:`lbrtrack.model.paramfile.read_arm_file`). Left at None, an emulated
link uses the emulator's own joints and a real robot the ``iiwa14-a2a7`` preset (named in the
session's summary and log metadata), never the simulator's table implicitly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lbrtrack.control.design import FSFDesign
from lbrtrack.control.runtime.controller import RIPPLE_COMPENSATIONS
from lbrtrack.control.runtime.factory import CONTROLLER_NAMES
from lbrtrack.control.runtime.own import own_law_names
from lbrtrack.control.runtime.watchdog import DEFAULT_WATCHDOG, WatchdogConfig
from lbrtrack.core.modes import POSITION_MODE
from lbrtrack.errors import FieldError
from lbrtrack.live.desired import ReanchorBlend
from lbrtrack.live.link import LinkSettings
from lbrtrack.model.friction import LinkFriction
from lbrtrack.model.paramfile import resolve_arm_params, resolve_params
from lbrtrack.model.params import JointParams
from lbrtrack.model.ripple import RippleModel
from lbrtrack.trajectories import Trajectory

__all__ = ["POSITION_MODE", "REAL_ROBOT_ARM_PRESET", "RunSettings", "TargetSettings"]


#: A2-A7 of a real robot when ``other_params`` is not given (a named, documented preset).
REAL_ROBOT_ARM_PRESET = "iiwa14-a2a7"


def _fail(owner: str, key: str, problem: str) -> None:
    """Raise the :class:`FieldError` of ``owner``'s field ``key`` (the CLI names its option)."""
    raise FieldError(f"{owner}: '{key}' {problem}", field=key, problem=problem)


@dataclass(frozen=True)
class TargetSettings:
    """``track``'s target pipeline: source spec (``natnet:SERVER``, ``udp:PORT``, ``csv:PATH``,
    ``synthetic[:SEED]``) or a :class:`~lbrtrack.targets.TargetSource`, the NatNet body, the
    mapping (default :class:`~lbrtrack.targets.A1PointingMapping`), conditioning config,
    ``latency`` of the synthetic/CSV source (s) and ``local`` address for NatNet/UDP.
    ``lockstep``: the source and the conditioner are driven from the loop on robot time (each
    cycle the samples delivered by then, a tick every tick period) instead of a pump thread on
    the wall clock: an emulated link and a path source (synthetic, CSV, a
    :class:`~lbrtrack.targets.sources.paced.PathSource`), deterministic and as fast as the
    lockstep emulator; the A1 twin of :attr:`lbrtrack.live.arm_session.ArmTargetSettings.
    lockstep`."""

    source: Any = "synthetic:0"
    body: str | None = None
    mapping: Any = None
    conditioning: Any = None
    latency: float = 0.012
    local: str = "0.0.0.0"
    lockstep: bool = False

    def __post_init__(self) -> None:
        lat = self.latency
        if isinstance(lat, bool) or not (
            isinstance(lat, int | float) and math.isfinite(lat) and lat >= 0.0
        ):
            _fail("TargetSettings", "latency", f"must be a finite number >= 0 s, got {lat!r}")
        if self.body is not None and not (isinstance(self.body, str) and self.body.strip()):
            _fail("TargetSettings", "body", f"must be a rigid body's name or id, got {self.body!r}")
        if not (isinstance(self.local, str) and self.local.strip()):
            _fail("TargetSettings", "local", f"must be an address, got {self.local!r}")
        if not isinstance(self.lockstep, bool):
            _fail("TargetSettings", "lockstep", f"must be a bool, got {self.lockstep!r}")

    def open(self, duration: float) -> Any:
        """The target source: ``source`` itself, or the spec opened (a synthetic or CSV path
        lasting ``duration`` s) by :func:`lbrtrack.targets.sources.factory.open_source`; a
        socket that cannot be opened on ``local`` is a :class:`~lbrtrack.errors.FieldError`."""
        if not isinstance(self.source, str):
            return self.source
        from lbrtrack.targets.sources.factory import open_source

        try:
            return open_source(
                self.source,
                body=self.body,
                local=self.local,
                duration=duration,
                latency=self.latency,
            )
        except OSError as exc:
            # udp:HOST:PORT names its own address; natnet and udp:PORT bind to ``local``
            own_host = self.source.startswith("udp:") and self.source.count(":") >= 2
            key = "source" if own_host else "local"
            where = self.source if own_host else f"{self.local!r}"
            _fail("TargetSettings", key, f"cannot open the target source on {where}: {exc}")


@dataclass(frozen=True)
class RunSettings:
    """One live tracking run (immutable, validated on construction).

    Attributes
    ----------
    controller : str
        A tracking controller name (torque mode) or ``"position-mode"``.
    desired : Trajectory or TargetSettings
        A trajectory (played relative to where A1 is when commanding starts) or a live target.
    link : LinkSettings
        Where the robot is (default: the in-process lockstep emulator).
    params : JointParams, str or None
        A1's parameters (a preset name or a parameter file; default ``paper-a1``).
    other_params : sequence of JointParams, str or None
        A2-A7 (module docstring).
    duration : float or None
        Seconds of COMMANDING_ACTIVE (default: the trajectory + ``settle``; 20 s for a target).
    settle : float
        Seconds after the trajectory, s (>= 0).
    log_path, stream_path : path or None
        Session log (CSV) and, for a target, the target stream (default ``LOG.targets.csv``).
    status_period : float
        Seconds between status-line calls (> 0).
    blend : ReanchorBlend or None
        The re-anchoring blend.
    pace : bool or None
        Keep robot time at the wall clock (default: on for live targets).
    handle_sigint : bool
        Ctrl-C ends the run cleanly.
    controller_options : mapping or None
        Fields of :class:`~lbrtrack.control.runtime.ControllerSettings` (all joints).
    design : FSFDesign or None
        A1's FSF design (``fsf``, ``model-based``; default each joint's
        :func:`~lbrtrack.control.fsf.fsf_design`).
    friction : LinkFriction or None
        A1's identified link friction for the model-based feedforward (default the linear ``bl``).
    native : bool or None
        The 1 kHz loop on the native core (True), on the Python path (False), or on the core
        when it is built and not switched off (None, :mod:`lbrtrack.native`).
    ripple : RippleModel or None
        A1's identified gearing ripple, referred to ``tau_d`` (a ``[ripple]`` table).
    ripple_compensation : str
        A1's ripple compensation: ``"none"``, ``"feedforward"`` or ``"spatial"``
        (:mod:`lbrtrack.control.runtime.controller`); anything but ``"none"`` needs ``ripple``
        and a torque controller. A2-A7 run uncompensated.
    view : LiveView or None
        A started :class:`lbrtrack.recording.view.LiveView` fed with the drained log rows
        from the Python thread (never the 1 kHz one) while the run lasts.
    watchdog : WatchdogConfig
        The saturation watchdog (:mod:`lbrtrack.control.runtime.watchdog`): when it trips
        the client stops replying (the robot holds) and the run fails.
    """

    controller: str
    desired: Trajectory | TargetSettings
    link: LinkSettings = field(default_factory=LinkSettings)
    params: JointParams | str | None = "paper-a1"
    other_params: Sequence[JointParams] | str | None = None
    duration: float | None = None
    settle: float = 0.5
    log_path: str | Path | None = None
    stream_path: str | Path | None = None
    status_period: float = 0.2
    blend: ReanchorBlend | None = None
    pace: bool | None = None
    handle_sigint: bool = True
    controller_options: Mapping[str, Any] | None = None
    design: FSFDesign | None = None
    friction: LinkFriction | None = None
    native: bool | None = None
    ripple: RippleModel | None = None
    ripple_compensation: str = "none"
    view: Any = None
    watchdog: WatchdogConfig = DEFAULT_WATCHDOG

    def __post_init__(self) -> None:
        names = (*CONTROLLER_NAMES, POSITION_MODE, *own_law_names())  # + registered laws
        if self.controller not in names:
            _fail(
                "RunSettings",
                "controller",
                f"must be one of {list(names)}, got {self.controller!r}",
            )
        if not isinstance(self.desired, TargetSettings) and not hasattr(self.desired, "sample"):
            _fail("RunSettings", "desired", "must be a Trajectory or TargetSettings")
        if not isinstance(self.link, LinkSettings):
            _fail("RunSettings", "link", f"must be LinkSettings, got {self.link!r}")
        for key in ("settle", "status_period"):
            value = getattr(self, key)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                _fail("RunSettings", key, f"must be a number >= 0 s, got {value!r}")
        if self.status_period == 0.0:
            _fail("RunSettings", "status_period", "must be > 0 s, got 0")
        d = self.duration
        if d is not None and (
            isinstance(d, bool) or not (isinstance(d, int | float) and math.isfinite(d))
        ):
            _fail("RunSettings", "duration", f"must be a number > 0 s, got {d!r}")
        if d is not None and d <= 0.0:
            _fail("RunSettings", "duration", f"must be > 0 s, got {d!r}")
        if self.design is not None and not isinstance(self.design, FSFDesign):
            _fail("RunSettings", "design", f"must be an FSFDesign, got {self.design!r}")
        if self.friction is not None and not isinstance(self.friction, LinkFriction):
            _fail("RunSettings", "friction", f"must be a LinkFriction, got {self.friction!r}")

        self._check_ripple()

    def _check_ripple(self) -> None:
        """``ripple_compensation`` is a known mode and has what it needs."""
        mode = self.ripple_compensation
        if mode not in RIPPLE_COMPENSATIONS:
            _fail(
                "RunSettings",
                "ripple_compensation",
                f"must be one of {list(RIPPLE_COMPENSATIONS)}, got {mode!r}",
            )
        if self.ripple is not None and not isinstance(self.ripple, RippleModel):
            _fail("RunSettings", "ripple", f"must be a RippleModel, got {self.ripple!r}")
        if mode == "none":
            return
        if self.ripple is None:
            _fail(
                "RunSettings",
                "ripple_compensation",
                f"{mode!r} needs a 'ripple' model (a [ripple] table)",
            )
        if self.controller == POSITION_MODE:
            _fail(
                "RunSettings",
                "ripple_compensation",
                f"{mode!r} needs a torque controller, not {POSITION_MODE!r}",
            )

    @property
    def live(self) -> bool:
        """True for a live target (``track``), False for a trajectory (``run``)."""
        return isinstance(self.desired, TargetSettings)

    def joint_params(self) -> tuple[tuple[JointParams, ...], str]:
        """The seven joints' parameters (A1 first) and where A2-A7 came from.

        Returns
        -------
        tuple
            ``(params7, source)``; ``source`` names the preset, the file or the emulator.
        """
        a1 = self.params if isinstance(self.params, JointParams) else resolve_params(self.params)
        others = self.other_params
        if others is None and self.link.emulated:
            rest = tuple(self.link.require_harness().emulated_arm_params())
            source = "emulator (its simulated joints)"
        elif others is None or isinstance(others, str | Path):
            spec = REAL_ROBOT_ARM_PRESET if others is None else others
            rest = resolve_arm_params(spec)
            source = f"preset {spec}" if str(spec).lower() == REAL_ROBOT_ARM_PRESET else str(spec)
        else:
            rest = tuple(others)
            source = "given"
        if len(rest) != 6 or not all(isinstance(p, JointParams) for p in rest):
            _fail(
                "RunSettings", "other_params", f"needs 6 parameter sets for A2-A7, got {len(rest)}"
            )
        return (a1, *rest), source
