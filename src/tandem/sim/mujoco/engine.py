"""The ``mujoco`` engine behind :class:`tandem.sim.engine.Engine`.

MuJoCo and the scene builder are imported when a scenario is built, not when the
registry is, so that ``tandem`` commands that run no MuJoCo scenario never load them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tandem.results import Results
    from tandem.scenario import MujocoScenario
    from tandem.sim.mujoco.setup import CarrySetup

__all__ = ["MujocoEngine"]


class MujocoEngine:
    """Real arms carrying a free object in MuJoCo, built from the same URDFs."""

    name = "mujoco"

    def build(self, scenario: MujocoScenario) -> CarrySetup:
        from tandem.sim.mujoco.setup import build_setup

        return build_setup(scenario)

    def run(self, setup: CarrySetup, *, progress: Callable[[float], None] | None = None) -> Results:
        from tandem.sim.mujoco.run import carry_results, run_carry_setup

        return carry_results(run_carry_setup(setup, progress=progress))
