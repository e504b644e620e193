"""The typed summary: one pydantic model per kind of run, its fields the keys of
``summary.json`` (docs/summary.md).

* :class:`PaperSummary`: the paper engine's two-arm files (``[leader]``, ``[follower]``);
* :class:`TeamSummary`: its N-arm files (``[[arms]]``);
* :class:`MujocoSummary`: the ``mujoco`` engine;

each on :class:`Summary`, the keys every run writes. The models forbid a key they do not
declare, so a key an engine writes and the docs do not explain is an error, not a
surprise. A field without a default is a key every such run writes (``always`` in the
docs' *present* column); one with the default None may be absent (``certified``,
``folder``, ``video``). A number that does not exist (NaN, a V that is not defined) is
null in the JSON and None here. Each field's description ends with its unit (``[s]``,
``[–]`` for a dimensionless number; none for what is not a number), and
``json_schema_extra["unit"]`` holds it.

:func:`parse_summary` picks the model from ``scenario.engine`` and the keys and
validates; :attr:`tandem.results.Results.typed_summary` calls it. A new key is a field
on its model and a row in docs/summary.md; ``tests/test_summary.py`` holds the two
together, engine by engine.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from tandem.errors import ResultsError

__all__ = [
    "KINDS",
    "ActuatorInfo",
    "CalibrationInfo",
    "ModelErrorInfo",
    "MujocoScenarioInfo",
    "MujocoSummary",
    "PaperScenarioInfo",
    "PaperSummary",
    "ScenarioInfo",
    "SensorInfo",
    "Summary",
    "TeamScenarioInfo",
    "TeamSummary",
    "model_for",
    "parse_summary",
    "unit_of",
    "units",
]

Number = float | None
"""A number of the summary: null in the JSON when it does not exist (NaN)."""


def _key(description: str, unit: str = "", **kwargs: Any) -> Any:
    """A field: its description with the unit at the end, and the unit itself."""
    text = f"{description} [{unit}]" if unit else description
    return Field(description=text, json_schema_extra={"unit": unit}, **kwargs)


def _optional(description: str, unit: str = "") -> Any:
    """A key that a run of this kind may leave out (None when it does)."""
    return _key(description, unit, default=None)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


# --- what ran --------------------------------------------------------------------------


class ScenarioInfo(_Model):
    """``scenario``: what ran, as every engine writes it."""

    name: str | None = _key("the scenario file's name (null when not given)")
    description: str | None = _key("the scenario file's description (null when not given)")
    engine: str = _key("the scenario's engine (`paper`, `mujoco`)")
    duration: float = _key("simulated length", "s")
    control_dt: float = _key("control period", "s")


class PaperScenarioInfo(ScenarioInfo):
    """``scenario`` of a two-arm paper run."""

    model: str = _key("the arms' model")
    dof: int = _key("the task's dimensions", "–")
    discrete: bool = _key("whether the loop is a zero-order hold")
    sensor_delay: float = _key("the force reading's delay", "s")


class TeamScenarioInfo(ScenarioInfo):
    """``scenario`` of an N-arm paper run."""

    model: list[str] = _key("the arms' models, leader first")
    arms: int = _key("how many arms the team has", "–")
    dof: int = _key("the task's dimensions", "–")


class MujocoScenarioInfo(ScenarioInfo):
    """``scenario`` of a MuJoCo run."""

    models: list[str] = _key("the arms' models, leader first")


# --- every run -------------------------------------------------------------------------


class Summary(_Model):
    """The keys of every run's summary (the base of the engines' models)."""

    passed: bool = _key("the verdict: the run completed and every check held")
    failures: list[str] = _key("one sentence per failed check (empty when passed)")
    scenario: ScenarioInfo = _key("what ran")
    t_end: float = _key("the last sample's time", "s")
    wall_time: float = _key("wall-clock time of the simulation", "s")
    incomplete: bool = _key("the run stopped early: partial results, passed is false")
    stop_reason: str | None = _key("why the run stopped early, or null")
    V0: Number = _key("V of eq 14 at the start (mujoco: of the final hold)", "J")
    V_final: Number = _key("V of eq 14 at the end", "J")
    final_force_error: Number = _key("the force error at the end", "N")
    tandem_version: str | None = _optional("the tandem that wrote the folder")
    timeseries_stride: int | None = _optional("timeseries.csv keeps every this-many-th sample", "–")


class _Certified(Summary):
    """The paper engine's certificate (eqs 14, 20 and the LaSalle step): two arms and N."""

    diverged: bool = _key("the state left the divergence limit and the run stopped")
    certificate_checked: bool = _key("the gains are inside the proof and there were samples")
    wall_budget: float = _key("the run's wall-clock budget", "s")
    axes: list[str] = _key("the task axes' names")
    leader_target: list[Number] = _key("x1d", "m")
    follower_target: list[Number] = _key("x2d of eq 16", "m")
    desired_force: list[Number] = _key("F_d", "N")
    final_position_error: Number = _key("|e1| at the last sample", "m")
    V_nonincreasing: bool | None = _optional("V never rose by more than rise_tolerance")
    vdot_nonpositive: bool | None = _optional("the predicted V̇ stayed ≤ 0")
    converged: bool | None = _optional("e1, e2, e_f and V all converged")
    converged_e1: bool | None = _optional("tail_e1 ≤ position_tol")
    converged_e2: bool | None = _optional("tail_e2 ≤ position_tol")
    converged_ef: bool | None = _optional("tail_ef ≤ force_tol")
    converged_energy: bool | None = _optional("tail_energy ≤ energy_tolerance")
    max_rise: Number = _optional("largest rise of V above its running minimum", "J")
    rise_tolerance: Number = _optional("rtol·|V0| + atol", "J")
    max_Vdot: Number = _optional("largest slope of V between samples", "W")  # noqa: N815
    max_Vdot_predicted: Number = _optional("largest predicted V̇", "W")  # noqa: N815
    vdot_mismatch: Number = _optional("largest gap between numeric and predicted V̇", "W")
    final_e1: Number = _optional("|e1| at the last sample", "m")
    final_e2: Number = _optional("|e2| at the last sample", "m")
    final_ef: Number = _optional("|e_f| at the last sample", "N")
    tail_e1: Number = _optional("largest |e1| after settle_time", "m")
    tail_e2: Number = _optional("largest |e2| after settle_time", "m")
    tail_ef: Number = _optional("largest |e_f| after settle_time", "N")
    tail_energy: Number = _optional("largest V after settle_time", "J")
    position_tol: Number = _optional("the position tolerance of the certificate", "m")
    force_tol: Number = _optional("the force tolerance of the certificate", "N")
    energy_tolerance: Number = _optional("max(energy_rtol·|V0|, atol)", "J")
    settle_time: Number = _optional("start of the settling window", "s")
    duration: Number = _optional("t_end − t_0 of the certified samples", "s")
    samples: int | None = _optional("number of samples certified", "–")


class PaperSummary(_Certified):
    """A two-arm paper run's summary."""

    scenario: PaperScenarioInfo = _key("what ran")
    final_follower_error: Number = _key("|e2| at the last sample", "m")
    solver_method: str = _key("the integrator the run used")
    solver_note: str | None = _key("why the integrator changed, or null")


class TeamSummary(_Certified):
    """An N-arm paper run's summary (``[[arms]]`` files)."""

    scenario: TeamScenarioInfo = _key("what ran")
    arms: int = _key("how many arms the team has", "–")
    theta_final: list[Number] = _key("each arm's share θ_k at the end, leader first", "–")
    object_mass: float = _key("the object's true mass", "kg")
    load_mass_model: float = _key("the mass the desired wrenches are computed for", "kg")
    load_imbalance: list[Number] = _key("w − Σ G_k F_d,k", "N, N m")
    load_balanced: bool | None = _optional("the desired wrenches sum to the load")
    load_balance_max_power: Number = _optional("largest load-balance power", "W")
    load_balance_work: Number = _optional("the load-balance term's integral", "J")
    share_rate_max_power: Number = _optional("largest share-rate power", "W")


class ModelErrorInfo(_Model):
    """``model_error``: how the controller's model differed from the plant, and what was
    drawn (per arm, leader first), so that the controller's model can be rebuilt."""

    seed: int = _key("the draw's seed", "–")
    link_mass: float = _key("each link's mass (and inertia) off by this fraction", "–")
    link_com: float = _key("each centre of mass moved by this fraction of its offset", "–")
    armature: float = _key("each joint's armature off by this fraction", "–")
    joint_viscous: float = _key("the plant's extra viscous joint friction", "N m s/rad")
    joint_coulomb: float = _key("the plant's Coulomb joint friction", "N m")
    mass_factors: list[dict[str, float]] = _key("per arm, each link's mass factor", "–")
    com_shifts: list[dict[str, list[float]]] = _key(
        "per arm, each link's centre-of-mass shift in its link frame", "m"
    )
    armature_factors: list[list[float]] = _key("per arm, each joint's armature factor", "–")


class SensorInfo(_Model):
    """``sensor``: the wrist sensors as they were (``[sensor]``, docs/mujoco.md), what the
    controller did about them, and the delays they add to the force loop."""

    noise_force: float = _key("white noise per force axis", "N")
    noise_moment: float = _key("white noise per moment axis", "N m")
    bias: list[float] = _key("the constant offset, sensor frame", "N, N m")
    drift_force: float = _key("the bias's random walk per force axis", "N/√s")
    drift_moment: float = _key("the bias's random walk per moment axis", "N m/√s")
    latency: int = _key("the reading's age", "physics steps")
    saturation_force: Number = _key("the range per force axis (null: none)", "N")
    saturation_moment: Number = _key("the range per moment axis (null: none)", "N m")
    seed: int = _key("the noise's and drift's draw", "–")
    filter_cutoff: Number = _key("the controller's low-pass cutoff (null: none)", "Hz")
    bias_estimate_time: float = _key("the bias window before the grasp (0: none)", "s")
    latency_delay: float = _key("latency × physics_dt", "s")
    filter_delay: float = _key("the filter's delay of a slow signal", "s")
    sensor_delay: float = _key("their sum: the force loop's sensor delay", "s")
    delay_margin: Number = _key("τ* of the carry reduced to 1-D (null: none)", "s")
    within_delay_margin: bool = _key("sensor_delay < delay_margin")
    bias_estimate: list[list[float]] | None = _key("per wrist, the bias subtracted", "N, N m")
    bias_estimate_samples: int = _key("the readings the bias estimate averaged", "–")


class CalibrationInfo(_Model):
    """``calibration``: the joint-torque offset the controller measured before the grasp."""

    torque_offset_time: float = _key("its window before the grasp closed (0: none)", "s")
    torque_offsets: list[list[float]] | None = _key("per arm, the offset added", "N m")
    torque_offset_samples: int = _key("the control steps it averaged", "–")


class CertificateWork(_Model):
    """``certificate_work``: each bound term's work over the counted steps, and the
    imperfections' parts by name (null where the certificate is not checked)."""

    D: Number = _key("the laws' damping", "J")
    L: Number = _key("the load balance (the load estimate's error)", "J")
    R: Number = _key("the reference mismatch", "J")
    P: Number = _key("the leader's moving target", "J")
    W: Number = _key("the model error with the offset and friction", "J")
    A: Number = _key("the unfed reference acceleration", "J")
    S: Number = _key("the sensing", "J")
    H: Number = _key("the discretisation", "J")
    model: Number = _key("W's model error", "J")
    offset: Number = _key("W's torque offset", "J")
    friction: Number = _key("W's joint friction", "J")
    reading: Number = _key("S's reading less the truth", "J")
    jitter: Number = _key("H's torque jitter", "J")


class ActuatorInfo(_Model):
    """``actuators``: the motors' limits and what happened at them, per arm."""

    torque_rate_limit: Number = _key("the torque-rate limit (null: none)", "N m/s")
    effort_saturated_steps: list[int] = _key("per arm, steps a command passed its effort", "–")
    effort_saturated_fraction: list[float] = _key("per arm, that as a fraction of the steps", "–")
    rate_saturated_steps: list[int] = _key("per arm, steps the rate limit cut", "–")
    rate_saturated_fraction: list[float] = _key("per arm, that as a fraction of the steps", "–")
    max_effort_excess: list[Number] = _key("per arm, worst command beyond its effort", "N m")
    max_effort_excess_t: list[Number] = _key("when", "s")
    max_rate_excess: list[Number] = _key("per arm, worst command rate beyond the limit", "N m/s")
    max_rate_excess_t: list[Number] = _key("when", "s")


class FrictionInfo(_Model):
    """``friction``: a friction grasp's figures (``[grasp] kind = "friction"``)."""

    distribution: str = _key('the split: "paper" or "constrained"')
    friction: float = _key("the pads' friction coefficient μ", "–")
    grip: float = _key("the grip on each pad", "N")
    required_margin: Number = _key("the least margin the constrained split keeps", "–")
    max_slip: Number = _key("worst slip of a gripper's pads on the object (privileged)", "m")
    max_slip_t: Number = _key("when", "s")
    max_slip_arm: int | None = _key("which arm (0: the leader)", "–")
    max_slip_rate: Number = _key("worst |slip rate|", "m/s")
    max_slip_rate_t: Number = _key("when", "s")
    max_slip_rate_arm: int | None = _key("which arm", "–")
    min_friction_margin: Number = _key("least friction margin planned in the carry", "–")
    min_friction_margin_t: Number = _key("when", "s")
    min_friction_margin_arm: int | None = _key("at which grasp", "–")
    fallback_steps: int = _key("carry steps the constrained QP had no solution", "–")


class MujocoSummary(Summary):
    """A MuJoCo carry's summary."""

    scenario: MujocoScenarioInfo = _key("what ran")
    physics_dt: float = _key("physics step", "s")
    control_dt: float = _key("control period", "s")
    physics_substeps: int = _key("physics steps per control period", "–")
    realtime_factor: Number = _key("simulated seconds per wall-clock second", "–")
    controller_step_mean_us: float = _key("mean time of one controller step", "µs")
    true_object_mass: float = _key("the object's mass (privileged)", "kg")
    mass_estimate: Number = _key("the mass the controller identified", "kg")
    mass_error_fraction: Number = _key("|estimate − true| / true", "–")
    com_estimate_object: list[Number] | None = _key("identified centre of mass, object", "m")
    final_object_error: Number = _key("the object's distance from its target at the end", "m")
    max_internal_force_error: Number = _key(
        "largest |leader's force reading − its planned share| in the carry", "N"
    )
    static_sensor_sum_z: Number = _key("mean of F1 z + F2 z at rest", "N")
    weight_z: float = _key("−m g", "N")
    sensor_balance_error_fraction: Number = _key("sensor balance against the weight", "–")
    energy_ratio_optimal_vs_even: Number = _key("Σ|τ|² at θ* over Σ|τ|² at ½", "–")
    max_energy_ratio_step: Number = _key("that ratio's largest value at one step", "–")
    theta_final: Number = _key("θ*, the leader's share at the end", "–")
    shares_final: list[Number] = _key("each arm's share of the load at the end", "–")
    V_nonincreasing_in_hold: bool = _key("V climbed back at most 5 % of V0 in the hold")
    max_V_rise_in_hold: Number = _key("that climb", "J")  # noqa: N815
    hold_explained_work: Number = _key("the hold's work of the bound's terms but D", "J")
    final_force_error_mean: Number = _key("a follower's mean measured error, settled", "N")
    final_force_error_allowance: float = _key("that mean's noise allowance", "N")
    grasp_time: float = _key("when the grasp closed", "s")
    carry_start: float = _key("when the carry began", "s")
    hold_start: float = _key("when the final hold begins", "s")
    model_error: ModelErrorInfo = _key("the controller's model against the plant")
    sensor: SensorInfo = _key("the wrist sensors as they were")
    actuators: ActuatorInfo = _key("the motors' limits and what happened at them")
    calibration: CalibrationInfo = _key("what the controller measured before the grasp")
    tracking_settle_time: float = _key("not counted after the carry's start and the hold's", "s")
    tracking_passed: bool | None = _key("every tracking figure within its tolerance")
    max_follower_force_error: Number = _key("worst |true − held| force of a follower", "N")
    max_follower_force_error_t: Number = _key("when", "s")
    max_follower_force_error_arm: int | None = _key("which arm (0: the leader)", "–")
    follower_force_tolerance: list[float] | None = _key("each follower's tolerance", "N")
    max_follower_force_error_ratio: Number = _key("worst error over its tolerance", "–")
    max_follower_moment_error: Number = _key("worst |true − held| moment of a follower", "N m")
    max_follower_moment_error_t: Number = _key("when", "s")
    max_follower_moment_error_arm: int | None = _key("which arm", "–")
    max_internal_wrench_force_error: Number = _key("worst true internal force − planned", "N")
    max_internal_wrench_force_error_t: Number = _key("when", "s")
    max_internal_wrench_force_error_arm: int | None = _key("at which grasp", "–")
    max_internal_wrench_moment_error: Number = _key("worst true internal moment − planned", "N m")
    max_internal_wrench_moment_error_t: Number = _key("when", "s")
    max_internal_wrench_moment_error_arm: int | None = _key("at which grasp", "–")
    max_path_error: Number = _key("worst distance of the object from its path", "m")
    max_path_error_t: Number = _key("when", "s")
    max_held_force_jump: Number = _key("largest change of a held force in one step", "N")
    max_held_force_jump_t: Number = _key("when", "s")
    max_held_force_jump_arm: int | None = _key("which arm", "–")
    max_held_moment_jump: Number = _key("largest change of a held moment in one step", "N m")
    max_held_moment_jump_t: Number = _key("when", "s")
    max_held_moment_jump_arm: int | None = _key("which arm", "–")
    start_jump_allowance: list[float] | None = _key("the first jump's noise allowance", "N, N m")
    max_Vdot_excess: Number = _key("worst measured V̇ − its bound − allowance", "W")  # noqa: N815
    certificate_work: CertificateWork = _key("each bound term's work, counted")
    max_Vdot_excess_t: Number = _key("when", "s")  # noqa: N815
    max_Vdot_excess_phase: str | None = _key("path or hold", "–")  # noqa: N815
    max_Vdot_excess_measured: Number = _key("the measured V̇ there", "W")  # noqa: N815
    max_Vdot_excess_bound: Number = _key("the certificate's bound there", "W")  # noqa: N815
    max_Vdot_excess_allowance: Number = _key("the numerical allowance there", "W")  # noqa: N815
    Vdot_within_certificate: bool | None = _key("V̇ within its bound at every step")
    Vdot_certificate_failure: str | None = _key("why not, in one sentence")
    max_tracking_V: Number = _key("the tracking V's largest value", "J")  # noqa: N815
    first_Vdot_excess_t: Number = _key("the first step above the certificate", "s")  # noqa: N815
    first_Vdot_excess_phase: str | None = _key("path or hold", "–")  # noqa: N815
    video: str | None = _optional("the video's file name")
    friction: FrictionInfo | None = _optional("friction grasps: slip and margins")


KINDS: dict[str, type[Summary]] = {
    "paper": PaperSummary,
    "N-arm": TeamSummary,
    "mujoco": MujocoSummary,
}
"""The models by the names of docs/summary.md's engine column."""


def unit_of(model: type[BaseModel], name: str) -> str:
    """The unit of the field ``name`` of ``model`` ('' for what is not a number)."""
    extra = model.model_fields[name].json_schema_extra
    return str(extra.get("unit", "")) if isinstance(extra, dict) else ""


def units(model: type[BaseModel], prefix: str = "") -> dict[str, str]:
    """Every key of ``model`` (a nested model's dotted: ``scenario.duration``) → its unit
    ('' for what is not a number)."""
    out: dict[str, str] = {}
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        kind = info.annotation
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            out.update(units(kind, key + "."))
        else:
            out[key] = unit_of(model, name)
    return out


def model_for(summary: Mapping[str, Any]) -> type[Summary]:
    """The model of ``summary``: by ``scenario.engine``, and for the paper engine by
    whether it holds ``arms`` (an N-arm run). Raises :class:`ResultsError`."""
    scenario = summary.get("scenario")
    engine = scenario.get("engine") if isinstance(scenario, Mapping) else None
    if engine == "mujoco":
        return MujocoSummary
    if engine == "paper":
        return TeamSummary if "arms" in summary else PaperSummary
    raise ResultsError(
        f"a summary names its engine in scenario.engine ('paper' or 'mujoco'), got {engine!r:.60}"
    )


def parse_summary(summary: Mapping[str, Any], *, source: str = "the summary") -> Summary:
    """``summary`` (a ``summary.json``'s object) as its engine's model.

    Raises:
        ResultsError: a key it does not know, one it lacks, or a value of the wrong type:
            one line naming ``source`` and the first problem's key (and how many more).
    """
    if not isinstance(summary, Mapping):
        raise ResultsError(f"{source}: a summary is a mapping, got {type(summary).__name__}")
    model = model_for(summary)
    try:
        return model.model_validate(dict(summary))
    except ValidationError as exc:
        errors = exc.errors()
        first = errors[0]
        key = ".".join(str(part) for part in first["loc"]) or "(the summary)"
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        problem = {
            "extra_forbidden": "not a key of docs/summary.md",
            "missing": "missing",
        }.get(first["type"], first["msg"])
        raise ResultsError(
            f"{source}: {key}: {problem} for a {model.__name__}{more}".replace("\n", " ")
        ) from None
