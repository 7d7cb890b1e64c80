"""lbrtrack: link-position tracking for the KUKA LBR iiwa through FRI in torque mode.

The project follows "Toward controlling a KUKA LBR IIWA for interactive tracking": each joint is a
series-elastic system (motor inertia ``Jc`` with damping ``bc`` as seen through the internal torque
controller, spring ``K``, link inertia ``Jl`` with friction ``bl``), identified from chirp
experiments and controlled from motor position and joint torque.
"""

from lbrtrack.errors import LbrtrackError, ParameterError

__all__ = ["LbrtrackError", "ParameterError", "__version__"]
__version__ = "0.1.0"
