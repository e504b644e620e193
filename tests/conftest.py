"""Test-wide settings: MuJoCo renders offscreen (EGL) unless told otherwise.

MuJoCo picks its GL platform when it is first imported, so this is set before any test
module imports it (``tandem`` sets the same default when there is no display).
"""

from __future__ import annotations

import os

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
