"""Bounds that a scenario's schema and the library's checks share (one home, on the floor,
so that reading a scenario imports no engine and no solver)."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["CERTIFICATE_BOUNDS"]

#: The loosest tolerance :func:`certify` (and a scenario's ``[certificate]`` table)
#: accepts, by name. Looser ones would let a run whose V rose, or whose errors did not
#: converge, pass: ``rtol`` [-] and ``atol`` [J, and W for the predicted V̇] bound the
#: rise of V, ``energy_rtol`` [-] the energy left at the end, ``position_tol`` [m] and
#: ``force_tol`` [N] the final errors. ``settle_fraction`` [-] is a fraction (≤ 1).
CERTIFICATE_BOUNDS: Mapping[str, float] = MappingProxyType(
    {
        "rtol": 1e-2,
        "atol": 1e-3,
        "energy_rtol": 0.5,
        "position_tol": 1.0,
        "force_tol": 1e3,
        "settle_fraction": 1.0,
    }
)
