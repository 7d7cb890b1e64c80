"""Native-core tests are skipped, with the reason, when the core was not built."""

import pytest

from lbrtrack import native

requires_core = pytest.mark.skipif(
    native._core is None, reason="the native core is not built (no C++ compiler at install)"
)
