"""``lbrtrack demo``: the whole system on the built-in emulated robot, and its report.

- :mod:`.metrics`: endpoint error at the tip and end-to-end latency of a tracking session.
- :mod:`.report`: the HTML report (``lbrtrack-report/index.html``) with its PNG figures.
- :mod:`.pipeline`: emulator -> chirp -> identification -> FSF design -> hand tracking with
  every controller and the built-in position mode -> report.
"""
