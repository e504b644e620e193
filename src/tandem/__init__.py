"""tandem: two or more robot arms holding one object together.

Implements Kim, Jeon and Kim, *Position and Force Control for Two Robots with
Application to Load Distribution*: leader/follower position-force control with its
Lyapunov certificate (eqs 1–20) and energy-optimal load distribution (eqs 21–39).
"""

from __future__ import annotations

from tandem import errors
from tandem.errors import TandemError

__version__ = "0.1.0"

__all__ = [
    "TandemError",
    "__version__",
    "errors",
]
