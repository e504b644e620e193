"""The gain rules' former home: they live in :mod:`tandem.control.gains`.

Kept so that modules written against the old name (``scenario.py``, ``carry.py``) keep
importing; new code imports :mod:`tandem.control.gains`.
"""

from __future__ import annotations

from tandem.control.gains import (
    FOLLOWER_GAIN_RULE,
    damping_matrix,
    follower_gain,
    gain_matrix,
    scalar_multiple,
)

__all__ = [
    "FOLLOWER_GAIN_RULE",
    "damping_matrix",
    "follower_gain",
    "gain_matrix",
    "scalar_multiple",
]
