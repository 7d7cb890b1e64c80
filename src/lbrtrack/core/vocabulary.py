"""The codes shared by the Python path and the native core: one source for both.

Every number that crosses between Python and C++ by value is defined here once: the
tracking laws, the native loop's command modes, the reference feedforwards, the FRI wire
versions, the decoder's reject reasons, why a native loop ended, the saturation watchdog's
reasons, the controllers' fault bits, the ``target`` column's status codes and the session
log's column names. The native
core's build turns this table into ``lbrtrack/vocabulary.hpp`` (CMake runs this file as a
script: ``python vocabulary.py OUT.hpp``), which the C++ headers
include instead of keeping their own copies; the compiled module exports the values it was
built with (``lbrtrack._core.VOCABULARY``), and :mod:`lbrtrack.native` refuses a core built
from another table. An install without the core uses these same values.

This module imports only the standard library (it runs before the package is installed).
"""

from __future__ import annotations

import sys
from enum import IntEnum, IntFlag

__all__ = [
    "ARM_CONSTANTS",
    "LOG_A1",
    "LOG_ARM",
    "LOG_ARM_EXTRA",
    "LOG_COLUMNS",
    "LOG_REQUIRED",
    "LOG_SENT",
    "REJECT_REASONS",
    "ArmFlag",
    "CycleMode",
    "EndReason",
    "Fault",
    "FeedforwardCode",
    "FriVersionCode",
    "Law",
    "Reject",
    "TargetCode",
    "WatchdogCode",
    "header",
    "table",
]


class Law(IntEnum):
    """The run-time tracking laws (eq. 11-14 and the model-based law)."""

    PD_INERTIAL = 0
    PD_STIFFNESS = 1
    FSF = 2
    MODEL_BASED = 3


class CycleMode(IntEnum):
    """The native loop's command modes, one cycle type each
    (``native/include/lbrtrack/cycles.hpp``; the Python path's client of each in brackets):
    A1 tracks in torque mode, A2-A7 hold (``TrackingClient``); A1 through the robot's
    position mode (``PositionClient``); the whole arm in torque mode (``ArmTrackingClient``);
    the whole arm in position mode (``ArmPositionClient``); an identification experiment on
    one joint (``ExperimentRun``)."""

    A1_TORQUE = 0
    A1_POSITION = 1
    ARM_TORQUE = 2
    ARM_POSITION = 3
    EXCITATION = 4


class FeedforwardCode(IntEnum):
    """The reference feedforwards' native codes (``ff_mode``; the choices of
    :class:`lbrtrack.control.runtime.feedforward.Feedforward`)."""

    NONE = 0
    INERTIAL = 1
    MODEL = 2
    MODEL_FOLLOWING = 3


class WatchdogCode(IntEnum):
    """Why the saturation watchdog tripped (0: it did not;
    :class:`lbrtrack.control.runtime.watchdog.WatchdogReason`)."""

    NONE = 0
    SATURATION = 1
    TRACKING_ERROR = 2
    FAULT = 3


class FriVersionCode(IntEnum):
    """The FRI wire versions the codec speaks (labels: the version strings)."""

    V1_11 = 0
    V1_14 = 1
    V2_5 = 2
    V2_7 = 3

    @property
    def label(self) -> str:
        """The version string (``"1.11"``, ...)."""
        return self.name[1:].replace("_", ".")


#: The decoder's reject reasons (``FriDecodeError.reason``); code = index + 1, 0 = accepted.
REJECT_REASONS: tuple[str, ...] = (
    "size",
    "frame",
    "crc",
    "parse",
    "required",
    "identifier",
    "joint_count",
    "non_finite",
    "structure",
    "missing",
)

#: The decode result codes: 0 accepted, then :data:`REJECT_REASONS` in order.
Reject = IntEnum("Reject", [("OK", 0)] + [(r.upper(), i + 1) for i, r in enumerate(REJECT_REASONS)])
Reject.__doc__ = "The decode result codes: 0 accepted, then the reject reasons in order."


class EndReason(IntEnum):
    """Why a session's loop ended (0 while it runs); :attr:`label` is the summary's text (the
    start of it: the Python loop adds the details, e.g. the silence's length). The native
    loop ends itself with codes 1-7 (6: the saturation watchdog tripped, 7: implausible
    measurements); 8-12 are the endings the watching Python thread decides."""

    RUNNING = 0
    STOPPED = 1
    DONE = 2
    IDLE = 3
    SOCKET_ERROR = 4
    DROPOUT = 5
    WATCHDOG = 6
    IMPLAUSIBLE = 7
    INTERRUPTED = 8
    EMULATOR_STOPPED = 9
    SILENT = 10
    NO_COMMANDING = 11
    WALL_CLOCK = 12

    @classmethod
    def of(cls, text: str) -> EndReason:
        """The reason of a summary's ``"ended"`` text (by its start; unknown texts: STOPPED)."""
        for reason in sorted(cls, key=lambda r: -len(r.label)):
            if text.startswith(reason.label):
                return reason
        return cls.STOPPED

    @property
    def label(self) -> str:
        """The summary's ``"ended"`` text of this reason."""
        return _END_LABELS[self]


_END_LABELS = {
    EndReason.RUNNING: "running",
    EndReason.STOPPED: "stopped",
    EndReason.DONE: "done",
    EndReason.IDLE: "robot ended the session (IDLE)",
    EndReason.SOCKET_ERROR: "socket error",
    EndReason.DROPOUT: "robot left commanding",
    EndReason.WATCHDOG: "watchdog",
    EndReason.IMPLAUSIBLE: "implausible measurements: commanding ended",
    EndReason.INTERRUPTED: "interrupted",
    EndReason.EMULATOR_STOPPED: "emulator stopped",
    EndReason.SILENT: "robot silent",
    EndReason.NO_COMMANDING: "no COMMANDING_ACTIVE",
    EndReason.WALL_CLOCK: "wall-clock limit",
}


class Fault(IntFlag):
    """The controllers' latched fault bits (``ControllerState.fault``)."""

    NONE = 0
    REF_NONFINITE = 1  # NaN or inf in the desired position or a derivative
    REF_POSITION = 2
    REF_VELOCITY = 4
    REF_ACCELERATION = 8
    MEASUREMENT = 16


class TargetCode(IntEnum):
    """The log's ``target`` column: what the desired motion is doing."""

    OK = 0
    NOT_STARTED = 1
    STALE = 2
    REJECTED = 3
    REACQUIRING = 4
    LIMITED = 5
    PUBLISHER = 6


#: The coupled arm's per-joint constants, the columns of the (7, 20) array the native sample
#: (``CoupledArmCore``) is given, in order (C++ ``c<name>``): motor inertia, torque-loop gains,
#: stiffness, ripple (amplitude, wavenumber, phase), motor and link friction (static, Coulomb,
#: inverse Stribeck velocity, compensation, deadzone; viscous), slew step, encoder resolution,
#: offset, free-joint flag, gravity compensation flag.
ARM_CONSTANTS: tuple[str, ...] = (
    "Jm", "Kd", "K", "RAmp", "RK", "RPh", "MfS", "MfC", "MfIv", "MfComp", "MfDz", "LfS",
    "LfC", "LfIv", "LfVisc", "SlStep", "EncRes", "Offset", "Free", "GComp",
)  # fmt: skip


class ArmFlag(IntFlag):
    """The coupled arm sample's non-idealities switched on (``CoupledArmCore``'s flags)."""

    NONE = 0
    RIPPLE = 1
    MOTOR_FRICTION = 2
    LINK_FRICTION = 4
    SLEW = 8
    SENSORS = 16


#: The columns every recording starts with (t s, tau_d N m, theta_m rad, tau_J N m).
LOG_REQUIRED: tuple[str, ...] = ("t", "tau_d", "theta_m", "tau_J")
#: A1's session columns after :data:`LOG_REQUIRED`.
LOG_A1: tuple[str, ...] = (
    "theta_l_est",
    "theta_l_des",
    "omega_l_des",
    "fault",
    "faults_other",
    "state",
    "quality",
    "active",
    "target",
    "blend",
    "t_local",
)
#: A2-A7's measured theta_m (rad), tau_J (N m) and commanded tau_d (N m).
LOG_ARM: tuple[str, ...] = tuple(
    f"{name}_A{j}" for name in ("theta_m", "tau_J", "tau_d") for j in range(2, 8)
)
#: A1's torque as sent after the guard (N m), beside the law's output ``tau_d``.
LOG_SENT: tuple[str, ...] = ("tau_sent",)
#: The whole-arm sessions' A2-A7 link estimates and targets (rad).
LOG_ARM_EXTRA: tuple[str, ...] = tuple(f"theta_l_est_{i}" for i in range(2, 8)) + tuple(
    f"theta_l_des_{i}" for i in range(2, 8)
)
#: Every column of the native log ring, in order.
LOG_COLUMNS: tuple[str, ...] = LOG_REQUIRED + LOG_A1 + LOG_ARM + LOG_SENT + LOG_ARM_EXTRA

_ENUMS: tuple[tuple[str, type[IntEnum] | type[IntFlag]], ...] = (
    ("LAW", Law),
    ("FEEDFORWARD", FeedforwardCode),
    ("WATCHDOG", WatchdogCode),
    ("FRI_VERSION", FriVersionCode),
    ("REJECT", Reject),
    ("END_REASON", EndReason),
    ("FAULT", Fault),
    ("TARGET", TargetCode),
    ("CYCLE_MODE", CycleMode),
)


def table() -> dict[str, dict[str, int] | tuple[str, ...]]:
    """Every shared code as plain data: ``{"LAW": {"PD_INERTIAL": 0, ...}, ...,
    "LOG_COLUMNS": (...)}`` (what the compiled core exports as ``VOCABULARY``)."""
    out: dict[str, dict[str, int] | tuple[str, ...]] = {
        key: {m.name: int(m.value) for m in enum} for key, enum in _ENUMS
    }
    out["FAULT"] = {m.name: int(m.value) for m in Fault.__members__.values()}
    out["ARM_FLAG"] = {m.name: int(m.value) for m in ArmFlag.__members__.values()}
    out["ARM_CONSTANTS"] = ARM_CONSTANTS
    out["LOG_COLUMNS"] = LOG_COLUMNS
    return out


def _cxx_enum(name: str, prefix: str, members: dict[str, int], count: str | None = None) -> str:
    def camel(key: str) -> str:
        return "".join(part.capitalize() for part in key.lower().split("_"))

    lines = [f"enum {name} : int {{"]
    lines += [f"  {prefix}{camel(k)} = {v}," for k, v in members.items()]
    if count:
        lines.append(f"  {count} = {max(members.values()) + 1},")
    lines.append("};")
    return "\n".join(lines)


def header() -> str:
    """The C++ header of this table (``lbrtrack/vocabulary.hpp``, generated at build time)."""
    data = table()
    cxx_law = {"PD_INERTIAL": "kPDInertial", "PD_STIFFNESS": "kPDStiffness", "FSF": "kFSF"}
    law = {cxx_law.get(m.name, "kModelBased"): int(m) for m in Law}
    versions = ", ".join(f"{m.name} = {int(m)}" for m in FriVersionCode)
    reject = _cxx_enum("Reject", "k", data["REJECT"], count="kRejectCount")  # type: ignore[arg-type]
    end = _cxx_enum("EndReason", "k", data["END_REASON"])  # type: ignore[arg-type]
    end = end.replace("kIdle", "kEndIdle").replace("kDropout", "kEndDropout")
    end = end.replace("kWatchdog", "kEndWatchdog").replace("kImplausible", "kEndImplausible")
    cxx_ff = {"NONE": "kFFNone", "INERTIAL": "kFFInertial", "MODEL": "kFFModel"}
    feedforward = {cxx_ff.get(m.name, "kFFFollowing"): int(m) for m in FeedforwardCode}
    watchdog = _cxx_enum("WatchdogReason", "kWd", data["WATCHDOG"])  # type: ignore[arg-type]
    cycle_mode = _cxx_enum("CycleMode", "kMode", data["CYCLE_MODE"])  # type: ignore[arg-type]
    faults = "\n".join(
        f"constexpr int kFault{''.join(p.capitalize() for p in k.lower().split('_'))} = {v};"
        for k, v in data["FAULT"].items()  # type: ignore[union-attr]
        if v
    ).replace("kFaultRefNonfinite", "kFaultRefNonFinite")
    targets = "\n".join(
        f"constexpr int kTarget{''.join(p.capitalize() for p in m.name.lower().split('_'))}"
        f" = {int(m)};"
        for m in TargetCode
    )
    names = ",\n".join(f'    "{c}"' for c in LOG_COLUMNS)
    arm_cols = ", ".join(f"c{c}" for c in ARM_CONSTANTS)
    arm_names = ", ".join(f'"{c}"' for c in ARM_CONSTANTS)
    arm_flags = "\n".join(
        f"constexpr int kArm{''.join(p.capitalize() for p in m.name.lower().split('_'))}"
        f" = {int(m)};"
        for m in ArmFlag
        if int(m)
    )
    reasons = ", ".join(f'"{r}"' for r in ("ok", *REJECT_REASONS))

    def pairs(key: str) -> str:
        return ", ".join(f'{{"{k}", {v}}}' for k, v in data[key].items())  # type: ignore[union-attr]

    return f"""// Generated from src/lbrtrack/core/vocabulary.py at build time: do not edit.
// The codes shared by the Python path and the native core (one source for both).
#pragma once

namespace lbrtrack {{

enum Law : int {{ {", ".join(f"{k} = {v}" for k, v in law.items())} }};
enum FeedforwardMode : int {{ {", ".join(f"{k} = {v}" for k, v in feedforward.items())} }};
{watchdog}
{cycle_mode}
enum Version : int {{ {versions} }};
{reject}
{end}
{faults}
{targets}

// Session log ring: the required columns, A1's, A2-A7's (LOG_ARM), A1's torque as sent
// (tau_sent) and the arm's extras.
constexpr int kLogRequiredColumns = {len(LOG_REQUIRED)};
constexpr int kLogA1Columns = {len(LOG_REQUIRED) + len(LOG_A1)};
constexpr int kLogSentColumn = kLogA1Columns + {len(LOG_ARM)};
constexpr int kLogA1SessionColumns = kLogSentColumn + {len(LOG_SENT)};
constexpr int kLogColumns = kLogA1SessionColumns + {len(LOG_ARM_EXTRA)};
inline const char* const kLogColumnNames[kLogColumns] = {{
{names}}};

// The coupled arm sample: columns of its (7, {len(ARM_CONSTANTS)}) constants, its flags.
enum ArmCol {{ {arm_cols}, kArmCols }};
{arm_flags}

inline const char* reject_name(int r) {{
  static const char* names[] = {{{reasons}}};
  return (r >= 0 && r < kRejectCount) ? names[r] : "?";
}}

struct NamedCode {{
  const char* name;
  int value;
}};
inline const NamedCode kLawCodes[] = {{{pairs("LAW")}}};
inline const NamedCode kFeedforwardCodes[] = {{{pairs("FEEDFORWARD")}}};
inline const NamedCode kWatchdogCodes[] = {{{pairs("WATCHDOG")}}};
inline const NamedCode kFriVersionCodes[] = {{{pairs("FRI_VERSION")}}};
inline const NamedCode kRejectCodes[] = {{{pairs("REJECT")}}};
inline const NamedCode kEndReasonCodes[] = {{{pairs("END_REASON")}}};
inline const NamedCode kFaultCodes[] = {{{pairs("FAULT")}}};
inline const NamedCode kTargetCodes[] = {{{pairs("TARGET")}}};
inline const NamedCode kArmFlagCodes[] = {{{pairs("ARM_FLAG")}}};
inline const NamedCode kCycleModeCodes[] = {{{pairs("CYCLE_MODE")}}};
inline const char* const kArmConstantNames[kArmCols] = {{{arm_names}}};

}}  // namespace lbrtrack
"""


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python vocabulary.py OUT.hpp")
    with open(sys.argv[1], "w", encoding="utf-8") as out:
        out.write(header())
