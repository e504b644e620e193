"""The paper engine with an object and N arms (issue 8): the star of wrist springs.

The reference integrations here are written from the equations of docs/stability.md
("N arms and an object"), independently of the engine's code.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from tandem.cli import app
from tandem.errors import ScenarioError
from tandem.sim import parse_scenario, run_scenario
from tandem.sim.star.setup import ImbalanceWarning

G = 9.81


def star_text(
    dof: int,
    arms: int,
    *,
    duration: float = 1.0,
    control_dt: float = 0.005,
    payload: float | None = None,
    extra_arm: str = "",
    top: str = "",
    load: str = "",
) -> str:
    """An N-arm point scenario: the object hangs along z (dof 3) or along axis 0 (dof 1)."""
    gravity = "[0.0, 0.0, -9.81]" if dof >= 3 else "[-9.81, 0.0, 0.0]"
    target = ["-0.2", "0.05", "0.1", "0.0", "0.0", "0.0"][:dof]
    masses, stiff, gains = [2.0, 3.0, 1.5, 2.5], [1000.0, 800.0, 1200.0, 900.0], [0.5, 1.0, 0.2]
    grasps = ["[-0.3, 0.0, 0.0]", "[0.3, 0.0, 0.0]", "[0.0, 0.3, 0.0]", "[0.0, -0.3, 0.0]"]
    if dof == 1:
        grasps = ["[-0.3, 0.0, 0.0]", "[0.3, 0.0, 0.0]", "[0.1, 0.0, 0.0]", "[-0.1, 0.0, 0.0]"]
    lines = [
        f'engine = "paper"\nduration = {duration}\ncontrol_dt = {control_dt}\ndof = {dof}\n{top}',
        f"[object]\nmass = 2.0\nsize = [0.6, 0.6, 0.1]\ngravity = {gravity}",
        "[load]" + ("" if payload is None else f"\nmass = {payload}") + load,
    ]
    for k in range(arms):
        entry = [
            "[[arms]]",
            f'role = "{"leader" if k == 0 else "follower"}"',
            f"mass = {masses[k]}",
            f"grasp = {grasps[k]}",
            f"stiffness = {stiff[k]}",
        ]
        if k == 0:
            entry += ["kp = 100.0", "kv = 20.0", f"target = [{', '.join(target)}]"]
        else:
            entry.append(f"kf = {gains[k - 1]}")
        lines.append("\n".join(entry) + ("\n" + extra_arm if k == arms - 1 else ""))
    return "\n".join(lines) + "\n"


def reference(dof: int, arms: int, duration: float, dt: float, payload: float | None = None):
    """An independent integration of the star's closed loop with equal shares (point arms,
    B = 0: θ_k = 1/N), and V of docs/stability.md."""
    masses, stiff, gains = [2.0, 3.0, 1.5, 2.5], [1000.0, 800.0, 1200.0, 900.0], [0.5, 1.0, 0.2]
    offsets = np.array([[-0.3, 0, 0], [0.3, 0, 0], [0, 0.3, 0], [0, -0.3, 0]])[:arms, :dof]
    if dof == 1:
        offsets = np.array([[-0.3], [0.3], [0.1], [-0.1]])[:arms]
    g = np.zeros(dof)
    g[2 if dof >= 3 else 0] = -G
    w = 2.0 * g
    fd = (2.0 if payload is None else payload) * g / arms
    target = np.array([-0.2, 0.05, 0.1][:dof])
    n = dof

    def unpack(s):
        x = s[: arms * n].reshape(arms, n)
        v = s[arms * n : 2 * arms * n].reshape(arms, n)
        return x, v, s[2 * arms * n : 2 * arms * n + n], s[2 * arms * n + n :]

    def forces(x, y):
        return np.array([stiff[k] * (y + offsets[k] - x[k]) for k in range(arms)])

    def rhs(_t, s):
        x, v, y, yd = unpack(s)
        f = forces(x, y)
        acc = np.empty_like(x)
        acc[0] = (-100.0 * (x[0] - target) - 20.0 * v[0] + f[0] - fd) / masses[0]
        for k in range(1, arms):
            acc[k] = (1 + gains[k - 1]) * (f[k] - fd) / masses[k]
        return np.concatenate([v.ravel(), acc.ravel(), yd, (w - f.sum(axis=0)) / 2.0])

    s0 = np.concatenate([offsets.ravel(), np.zeros(arms * n), np.zeros(2 * n)])
    times = np.linspace(0.0, duration, round(duration / dt) + 1)
    sol = solve_ivp(rhs, (0, duration), s0, t_eval=times, method="DOP853", rtol=1e-10, atol=1e-12)
    values = []
    for s in sol.y.T:
        x, v, y, yd = unpack(s)
        ef = forces(x, y) - fd
        value = 0.5 * masses[0] * v[0] @ v[0] + 50.0 * (x[0] - target) @ (x[0] - target)
        value += sum(0.5 * masses[k] * v[k] @ v[k] / (1 + gains[k - 1]) for k in range(1, arms))
        value += 0.5 * 2.0 * yd @ yd + sum(0.5 * ef[k] @ ef[k] / stiff[k] for k in range(arms))
        values.append(value)
    return sol.t, np.array(values), sol.y[2 * arms * n : 2 * arms * n + n].T


def run(text: str):
    return run_scenario(parse_scenario(text))


@pytest.mark.parametrize("dof", [1, 3])
@pytest.mark.parametrize("arms", [2, 3, 4])
def test_star_matches_an_independent_integration(dof, arms):
    results = run(star_text(dof, arms, duration=0.5))
    t, v_ref, y_ref = reference(dof, arms, 0.5, 0.005)
    v0 = v_ref[0]
    assert np.allclose(results.t, t)
    assert np.abs(results["V"] - v_ref).max() <= 1e-3 * v0
    assert np.abs(results.vector("y") - y_ref).max() <= 1e-6
    # balanced: V never rises (numerical noise only)
    slope = np.diff(results["V"]) / np.diff(results.t)
    assert slope.max() <= 1e-6 * v0
    assert results.summary["load_balanced"] and results.summary["V_nonincreasing"]
    assert np.allclose(results.summary["theta_final"], 1.0 / arms)


def test_wrong_payload_work_is_the_load_balance_term():
    results = run(star_text(3, 3, duration=0.5, control_dt=0.001, payload=1.5))
    s = results.summary
    assert not s["load_balanced"] and not s["passed"]
    assert any("do not balance the load" in f for f in s["failures"])
    t, v = results.t, results["V"]
    # V − V0 − ∫ dissipation is the load-balance work, within 1 %
    from scipy.integrate import cumulative_trapezoid

    dissipated = cumulative_trapezoid(results["Vdot_dissipation"], t, initial=0.0)
    work = cumulative_trapezoid(results["Vdot_load_balance"], t, initial=0.0)
    assert np.abs(v - v[0] - dissipated - work).max() <= 0.01 * np.abs(work).max()
    # and pointwise: numeric V̇ less the dissipation against the term
    inner = slice(5, -5)
    lhs = (results["Vdot"] - results["Vdot_dissipation"])[inner]
    term = results["Vdot_load_balance"][inner]
    assert np.abs(lhs - term).max() <= 0.01 * np.abs(term).max()
    # the term is ẏᵀ(w − Σ F_d,k) = ẏ_z (m − m̂) g_z
    assert np.allclose(
        term,
        results["y_2"][inner] * 0 + np.gradient(results["y_2"], t)[inner] * (-0.5 * G),
        rtol=0.02,
        atol=1e-3,
    )


def test_hand_given_wrenches_that_do_not_balance_warn():
    text = star_text(1, 2, duration=0.05, load="\ndesired_wrenches = [[-5.0], [-5.0]]")
    with pytest.warns(ImbalanceWarning, match=r"load\.desired_wrenches.*\[-9\.62\]"):
        results = run(text)
    assert results.summary["load_imbalance"] == pytest.approx([-9.62])


def test_hand_given_wrenches_that_balance_do_not_warn():
    text = star_text(1, 2, duration=0.05, load="\ndesired_wrenches = [[-9.81], [-9.81]]")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = run(text)
    assert results.summary["load_balanced"]


BAD = [
    ("no_leader", lambda t: t.replace('role = "leader"', 'role = "follower"\nkf = 0.5', 1)
     .replace("kp = 100.0\nkv = 20.0\ntarget = [-0.2, 0.05, 0.1]\n", ""), "arms[0].role"),
    ("two_leaders", lambda t: t
     .replace('role = "follower"\nmass = 3.0', 'role = "leader"\nmass = 3.0')
     .replace("kf = 0.5", "kp = 1.0\nkv = 1.0\ntarget = [0.0, 0.0, 0.0]"), "arms[1].role"),
    ("kf", lambda t: t.replace("kf = 0.5", "kf = -1.0"), "arms[1].kf"),
    ("grasp", lambda t: t.replace("grasp = [0.3, 0.0, 0.0]", "grasp = [0.31, 0.0, 0.0]"),
     "arms[1].grasp"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "edit", "key"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_its_key(name, edit, key, tmp_path):
    text = edit(star_text(3, 3, duration=0.05))
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert info.value.key == key
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    outcome = CliRunner().invoke(app, ["simulate", str(path), "-o", str(tmp_path / "o")])
    assert outcome.exit_code == 2, outcome.output
    assert key in outcome.output


@pytest.mark.parametrize("arms", [0, 1])
def test_zero_or_one_arm_is_refused(arms):
    text = star_text(3, 2, duration=0.05)
    head, *entries = text.split("[[arms]]")
    text = "arms = []\n" + head if arms == 0 else head + "[[arms]]" + entries[0]
    with pytest.raises(ScenarioError, match="at least one follower") as info:
        parse_scenario(text)
    assert info.value.key == "arms"


def test_unproven_kf_runs_as_a_limits_study():
    text = star_text(3, 2, duration=0.05, top="unproven = true").replace("kf = 0.5", "kf = -1.5")
    results = run(text)
    assert not results.summary["passed"] and not results.summary["certificate_checked"]


def test_two_arms_at_the_same_base_pose_are_refused():
    text = ARMS.replace("base = [1.0, 0.0, 0.0]\nyaw = 3.141592653589793", "base = [0.0, 0.0, 0.0]")
    with pytest.raises(ScenarioError, match="same base pose") as info:
        parse_scenario(text)
    assert info.value.key == "arms[1].base"


ARMS = """engine = "paper"
duration = 0.3
control_dt = 0.01
[object]
mass = 1.0
size = [0.6, 0.1, 0.1]
position = [0.5, 0.0, 0.4]
[[arms]]
role = "leader"
model = "panda"
base = [0.0, 0.0, 0.0]
grasp = [-0.1, 0.0, 0.0]
stiffness = 2000.0
kp = 300.0
kv = 60.0
target = [0.42, 0.0, 0.42]
[[arms]]
role = "follower"
model = "ur5"
base = [1.0, 0.0, 0.0]
yaw = 3.141592653589793
grasp = [0.1, 0.0, 0.0]
stiffness = 2000.0
kf = 0.5
"""


def test_a_panda_and_a_ur5_carry_the_object_with_theta_star():
    results = run(ARMS)
    s = results.summary
    assert s["load_balanced"] and s["V_nonincreasing"]
    assert sum(s["theta_final"]) == pytest.approx(1.0)
    # V against V0 + ∫ V̇ predicted (the share-rate term included)
    assert np.abs(results["V"] - results["V_pred"]).max() <= 2e-3 * s["V0"]
    joints = [results.vector(f"q{k}").shape[1] for k in (1, 2)]
    assert joints[0] != joints[1]  # two different arms in one team


def test_team_figures_draw_the_v_terms_and_the_shares(tmp_path):
    from tandem.present.team import team_figures

    results = run(star_text(3, 3, duration=0.1))
    figures = team_figures(results, headless=True)
    assert set(figures) == {"v_terms", "shares"}
    labels = [line.get_label() for line in figures["v_terms"].axes[0].get_lines()]
    assert sum("follower" in label for label in labels) == 2
    assert sum("sensor" in label for label in labels) == 3
    assert any("object" in label for label in labels)
    for name, fig in figures.items():
        fig.savefig(tmp_path / f"{name}.png")
    assert (tmp_path / "shares.png").stat().st_size > 0
