"""Test and demo harnesses that stand in for the robot (kept out of the robot-facing ``live``).

- :mod:`~lbrtrack.harness.emulated`: the in-process lockstep emulator behind a live session
  (:func:`default_emulator`, :func:`open_emulated_link`) and its ground truth
  (:func:`align_truth`).
"""

from lbrtrack.harness.emulated import (
    LIVE_COMMAND_DELAY_CYCLES,
    TRUTH_COLUMNS,
    align_truth,
    default_emulator,
    emulated_arm_params,
    open_emulated_link,
)

__all__ = [
    "LIVE_COMMAND_DELAY_CYCLES",
    "TRUTH_COLUMNS",
    "align_truth",
    "default_emulator",
    "emulated_arm_params",
    "open_emulated_link",
]
