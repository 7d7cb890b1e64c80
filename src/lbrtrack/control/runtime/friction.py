"""The link friction of the model-based feedforward: :class:`lbrtrack.model.friction.LinkFriction`.

Kept as an import path; the one friction type lives in :mod:`lbrtrack.model.friction`.
"""

from lbrtrack.model.friction import LinkFriction

__all__ = ["LinkFriction"]
