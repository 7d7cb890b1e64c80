"""Run-time (1 kHz) controllers of Sec. V: description/state split, safety, limits."""
