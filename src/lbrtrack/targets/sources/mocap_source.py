"""Vicon, Qualisys and other motion-capture systems as a target source, through the PyPI
``motioncapture`` package (libmotioncapture's Python binding; the optional extra
``lbrtrack[mocap]``).

``motioncapture.connect(TYPE, {"hostname": HOST, ...})`` opens a system of ``TYPE`` (``vicon``,
``qualisys``, ``optitrack``, ``vrpn``, ``mock``, ... as the installed package supports);
``waitForNextFrame()`` blocks (without the GIL) until the next frame, after which
``rigidBodies`` maps each tracked body's name to its ``position`` (m, numpy array) and
``rotation``. The binding exposes neither frame numbers nor the system's timestamps, so the
source numbers the frames itself and stamps them with the local clock on arrival
(``t_capture = t_receive``, ``t_send`` unknown): the latency estimator then sees only the
delivery jitter, and the tracker's own latency has to be measured once (docs/targets.md).

The connection is opened on the source's thread (``connect`` may block for as long as the
system does not answer), and the thread never dies: an exception from the package is counted,
reported in ``status`` and retried after ``retry_s``. A frame without the selected body is
counted (``frames_without_body``); a non-finite position is passed on as not valid.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from lbrtrack.errors import ParameterError
from lbrtrack.targets.sample import TargetSample

__all__ = [
    "MotionCaptureSource",
    "import_motioncapture",
]


def import_motioncapture() -> Any:
    """Import ``motioncapture`` or raise a :class:`ParameterError` saying how to get it."""
    from lbrtrack.core.extras import Extra, require_extra

    return require_extra("motioncapture", Extra.MOCAP, "a Vicon/Qualisys source")


class MotionCaptureSource:
    """Rigid-body positions of one body from a libmotioncapture system (see the module doc).

    Args:
        system: libmotioncapture type (``vicon``, ``qualisys``, ``optitrack``, ``mock`` ...).
        body: the rigid body's name as the system streams it.
        options: connection options (``hostname`` and whatever the system takes).
        retry_s: wait before reconnecting after an error, s.
        clock: local monotonic clock, s.
    """

    def __init__(
        self,
        system: str,
        body: str,
        options: dict[str, str] | None = None,
        retry_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ):
        self._mc = import_motioncapture()
        name = str(body).strip()
        if not name:
            raise ParameterError(f"--source {system}: needs --body NAME (the rigid body)")
        self.system = system
        self.body = name
        self.options = dict(options or {})
        self.retry_s = retry_s
        self.clock = clock
        self.frames = 0
        self.frames_without_body = 0
        self.errors = 0
        self.bodies_seen: set[str] = set()
        self._status = f"connecting to {system}" + (
            f" at {self.options['hostname']}" if "hostname" in self.options else ""
        )
        self._queue: deque[TargetSample] = deque(maxlen=256)
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"mocap-{system}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                system = self._mc.connect(self.system, self.options)
                self._status = "waiting for frames"
                while not self._stop.is_set():
                    system.waitForNextFrame()
                    self._on_frame(system.rigidBodies)
            except Exception as exc:  # the package's errors: count, say, retry
                self.errors += 1
                self._status = f"{self.system} error: {exc}".splitlines()[0]
                self._stop.wait(self.retry_s)

    def _on_frame(self, bodies: Any) -> None:
        t_receive = self.clock()
        self.frames += 1
        if len(self.bodies_seen) < 64:
            self.bodies_seen.update(bodies.keys())
        body = bodies.get(self.body)
        if body is None:
            self.frames_without_body += 1
            return
        x, y, z = (float(v) for v in body.position)
        valid = math.isfinite(x) and math.isfinite(y) and math.isfinite(z)
        sample = TargetSample(self.frames, t_receive, None, t_receive, x, y, z, valid)
        with self._cond:
            self._queue.append(sample)
            self._cond.notify()

    @property
    def status(self) -> str:
        """``"ok"`` while the body streams, else why not (connecting, error, body name)."""
        if self.frames and self.frames_without_body == self.frames:
            names = sorted(self.bodies_seen)
            return f"no rigid body named {self.body!r} (the {self.system} stream has {names})"
        if self.frames and self.frames > self.frames_without_body:
            return "ok"
        return self._status

    def read(self, timeout: float) -> TargetSample | None:
        """The next sample of the body, waiting up to ``timeout`` s."""
        with self._cond:
            if not self._queue and timeout > 0.0:
                self._cond.wait(timeout)
            return self._queue.popleft() if self._queue else None

    def close(self) -> None:
        """Stop the thread (it may sit in a blocking call of the package: a daemon, not
        joined past a short wait)."""
        self._stop.set()
        with contextlib.suppress(RuntimeError):
            self._thread.join(timeout=0.5)
        self._status = "closed"
