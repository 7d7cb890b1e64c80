"""Re-export of :class:`lbrtrack.core.reference.Reference` (its home is one layer down)."""

from lbrtrack.core.reference import Reference

__all__ = ["Reference"]
