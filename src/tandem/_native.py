"""Access to the optional C kernels (``tandem._kernels``).

The kernels are built with the package when a C compiler is available. Without them, or
with ``TANDEM_NO_KERNELS=1`` in the environment, every caller takes its NumPy path, which
gives the same results (the tests run both).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

try:
    if os.environ.get("TANDEM_NO_KERNELS", "") not in ("", "0"):
        raise ImportError("disabled by TANDEM_NO_KERNELS")
    from tandem import _kernels
except ImportError:  # pragma: no cover - depends on the build
    _kernels = None

AVAILABLE = _kernels is not None
"""Whether the C kernels are in use."""


def kernel(name: str) -> Callable[..., Any] | None:
    """The kernel ``name``, or None when the kernels are not available."""
    return None if _kernels is None else getattr(_kernels, name)
