"""tandem.stability.prove: the sympy derivation eq 14 → 15 → 20, and its failures."""

from __future__ import annotations

import pytest

from tandem.errors import InputError, ProofError, TandemError
from tandem.stability import Premises, StarPremises, TrackingPremises, derive, prove

STEP_KEYS = ("V", "Vdot", "closed_loop", "eq15", "eq19", "eq20")


def test_prove_holds_for_general_n_and_n_1_to_3(capsys):
    report = prove()
    assert report.holds
    assert report.derivations == ("general n", "n = 1", "n = 2", "n = 3")
    assert tuple(step.key for step in report.steps) == STEP_KEYS
    assert all(step.residual == "0" for step in report.steps)
    printed = capsys.readouterr().out
    for equation in ("eq 14", "eq 15", "eq 19", "eq 20"):
        assert equation in printed
    assert "eq 14 → eq 20 holds" in printed
    # the general-n steps show the expressions of the paper
    by_key = {step.key: step for step in report.steps}
    assert by_key["eq20"].expression == "-ė1ᵀ·kv·ė1"
    assert "ė_f" in by_key["eq15"].expression
    # every case derived is listed, and the verdict covers each
    assert [section.title for section in report.sections] == [
        "two arms, at rest", "N-arm object, at rest", "two arms, tracking",
        "N-arm object, tracking",
    ]  # fmt: skip
    assert all(section.holds for section in report.sections) and not report.all_failures
    assert report.tracking is not None and report.tracking.derivations == (
        "general n", "n = 1", "n = 2",
    )  # fmt: skip
    assert "Tracking a moving reference" in printed


def test_prove_quiet():
    report = prove(verbose=False, dimensions=(2,))
    assert report.holds and report.derivations == ("general n", "n = 2")
    assert "holds" in str(report)


@pytest.mark.parametrize(
    ("premises", "failing", "fails_in_1d"),
    [
        # the skew-symmetry of Ḋ − 2H is what removes ½ė1ᵀḊ1ė1 − ė1ᵀH1ė1
        (Premises(skew_symmetry=False), {"eq15", "eq20"}, True),
        # ė_f must be −ks(ė1 − ė2) for the sensor term to cancel (ė1 − ė2)ᵀ e_f
        (Premises(force_relation=False), {"eq19", "eq20"}, True),
        # a non-symmetric D keeps only its symmetric part in ½ ėᵀ D ė
        (Premises(symmetric_inertia=False), {"eq15", "eq20"}, False),
        (Premises(symmetric_gains=False), {"eq15", "eq19", "eq20"}, False),
        # a matrix kf with a configuration-dependent D2
        (Premises(follower_gain="matrix"), {"eq15", "eq20"}, False),
        # a general matrix kf even with a constant D2
        (Premises(follower_gain="matrix", constant_follower_inertia=True), {"eq15", "eq20"}, False),
    ],
)
def test_dropping_a_premise_breaks_the_proof(premises, failing, fails_in_1d):
    report = derive(premises, dimensions=(1, 2), tracking=False)
    assert not report.holds
    assert {step.key for step in report.failures} == failing
    for step in report.failures:
        assert "general n" in step.failed_in and "n = 2" in step.failed_in
        assert ("n = 1" in step.failed_in) == fails_in_1d
        assert step.residual != "0"
    with pytest.raises(ProofError, match="does not hold") as info:
        prove(verbose=False, premises=premises, dimensions=(), tracking=False)
    assert info.value.report is not None and not info.value.report.holds
    assert isinstance(info.value, TandemError)


def test_residual_of_missing_skew_symmetry_is_the_coriolis_term():
    report = derive(Premises(skew_symmetry=False), dimensions=(), tracking=False)
    residual = {step.key: step.residual for step in report.steps}["eq20"]
    assert "H1" in residual and "Ḋ1" in residual
    assert "H2" in residual and "Ḋ2" in residual


@pytest.mark.parametrize(
    "premises",
    [
        # a matrix kf with (I + kf)⁻¹ D2 symmetric and D2 constant: the valid matrix case
        Premises(follower_gain="matrix_symmetric_metric", constant_follower_inertia=True),
        # the optional follower damping: eq 20 gains −ė2ᵀ (kf+1)⁻¹ c ė2
        Premises(follower_damping=True),
        Premises(
            follower_gain="matrix_symmetric_metric",
            constant_follower_inertia=True,
            follower_damping=True,
        ),
        Premises(constant_follower_inertia=True),
    ],
)
def test_extensions_that_keep_the_proof(premises):
    report = prove(verbose=False, premises=premises, dimensions=(1, 2), tracking=False)
    assert report.holds


def test_follower_damping_appears_in_eq20():
    report = prove(
        verbose=False, premises=Premises(follower_damping=True), dimensions=(), tracking=False
    )
    eq20 = {step.key: step for step in report.steps}["eq20"].expression
    assert "ė2ᵀ·c·ė2" in eq20 and "kf + 1" in eq20


def test_bad_premises_and_dimensions():
    with pytest.raises(InputError, match="follower_gain"):
        Premises(follower_gain="diagonal")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="constant_follower_inertia"):
        Premises(follower_gain="matrix_symmetric_metric")
    with pytest.raises(InputError, match=r"1\.\.6"):
        derive(dimensions=(0,))
    with pytest.raises(InputError, match="nothing"):
        derive(dimensions=(), general=False)


# --- the N-arm object (a star of wrist springs) ------------------------------------

STAR_KEYS = ("V", "V_definite", "closed_loop", "eq15", "work", "eq20")


def test_prove_covers_the_n_arm_object_for_n_2_3_4(capsys):
    report = prove(dimensions=(), general=True)
    assert report.holds and report.star is not None and report.star.holds
    assert report.star.derivations == (
        "general n, N = 2", "n = 1, N = 2", "general n, N = 3", "n = 1, N = 3",
        "general n, N = 4", "n = 1, N = 4",
    )  # fmt: skip
    assert tuple(step.key for step in report.star.steps) == STAR_KEYS
    by_key = {step.key: step for step in report.star.steps}
    assert by_key["eq20"].expression == "-ė1ᵀ·kv·ė1"
    # V holds one follower term and one spring term per arm, and the object's energy
    assert "ẏᵀ·Do·ẏ/2" in by_key["V"].expression
    assert by_key["V"].expression.count("ks") == 2  # N = 2 is the one shown
    printed = capsys.readouterr().out
    assert "N-arm object" in printed and "eq 14 → eq 20 holds" in printed


def test_star_without_load_balance_leaves_the_work_term():
    report = derive(dimensions=(), star=StarPremises(load_balance=False), tracking=False)
    assert not report.holds and report.star is not None
    failures = {step.key: step for step in report.star.failures}
    assert set(failures) == {"eq20"}
    assert failures["eq20"].residual == "δᵀ·ẏ"  # ẏᵀ(w − Σ G_k F_d,k)
    assert set(failures["eq20"].failed_in) == {
        f"{kind}, N = {n}" for kind in ("general n", "n = 1") for n in (2, 3, 4)
    }
    with pytest.raises(ProofError, match="eq 20, star"):
        prove(verbose=False, dimensions=(), star=StarPremises(load_balance=False), tracking=False)


@pytest.mark.parametrize("kf", [-1.0, -1.5, -3.0])
def test_star_with_one_follower_at_kf_le_minus_one_fails(kf):
    star = StarPremises(arms=(3,), follower_kf=(None, kf))
    report = derive(dimensions=(), star=star, tracking=False)
    assert not report.holds and report.star is not None
    failed = {step.key for step in report.star.failures}
    assert "V_definite" in failed
    definite = {step.key: step for step in report.star.steps}["V_definite"]
    assert "follower 3" in definite.residual
    with pytest.raises(ProofError, match="does not hold"):
        prove(verbose=False, dimensions=(), star=star, tracking=False)


@pytest.mark.parametrize(
    "premises", [Premises(skew_symmetry=False), Premises(force_relation=False)]
)
def test_star_needs_the_shared_premises_too(premises):
    report = derive(premises, dimensions=(), star=StarPremises(arms=(2, 3)), tracking=False)
    assert report.star is not None and not report.star.holds
    assert "eq20" in {step.key for step in report.star.failures}


def test_star_premises_refuse_bad_arm_counts():
    with pytest.raises(InputError, match=r"2\.\.8"):
        StarPremises(arms=(1,))


# --- the star's follower damping -------------------------------------------------------


def test_star_follower_damping_appears_in_eq20_and_is_dissipative():
    star = StarPremises(arms=(3,))
    plain = derive(dimensions=(), star=star, tracking=False)
    damped = derive(Premises(follower_damping=True), dimensions=(), star=star, tracking=False)
    assert plain.star is not None and damped.star is not None
    assert plain.star.holds and damped.star.holds
    # the damped derivation is not the undamped one: each follower's −c_k ė_k is in the
    # closed loop, and V̇ carries its dissipation
    assert tuple(step.key for step in plain.star.steps) == STAR_KEYS
    assert tuple(step.key for step in damped.star.steps) == (*STAR_KEYS, "damping")
    plain_eq20 = {step.key: step for step in plain.star.steps}["eq20"].expression
    eq20 = {step.key: step for step in damped.star.steps}["eq20"].expression
    assert plain_eq20 == "-ė1ᵀ·kv·ė1" and "c2" not in plain_eq20
    assert "ė2ᵀ·c2·ė2/κ2" in eq20 and "ė3ᵀ·c3·ė3/κ3" in eq20 and eq20 != plain_eq20
    # dissipative: every follower's term is −ė_kᵀ c_k ė_k over κ_k = kf_k + 1 > 0
    damping = {step.key: step for step in damped.star.steps}["damping"]
    assert damping.holds and damping.expression == "-ė3ᵀ·c3·ė3/κ3 - ė2ᵀ·c2·ė2/κ2"
    assert set(damping.failed_in) == set()


def test_star_follower_damping_with_kf_below_minus_one_adds_energy():
    star = StarPremises(arms=(3,), follower_kf=(None, -1.5))
    report = derive(Premises(follower_damping=True), dimensions=(), star=star, tracking=False)
    assert report.star is not None
    failures = {step.key: step for step in report.star.failures}
    assert set(failures) == {"V_definite", "damping"}
    assert set(failures["damping"].failed_in) == {"general n, N = 3", "n = 1, N = 3"}
    assert "follower 3" in failures["damping"].residual
    assert "adds energy" in failures["damping"].residual


# --- tracking a moving reference, with feed-forward --------------------------------------

TRACKING_KEYS = ("V", "Vdot", "closed_loop", "error_loop", "eq15", "eq19", "eq20")
STAR_TRACKING_KEYS = ("V", "V_definite", "closed_loop", "error_loop", "eq15", "work", "eq20")


def test_tracking_with_feed_forward_holds_for_two_arms_and_the_star():
    report = prove(verbose=False, dimensions=(1,), star=StarPremises(arms=(2, 3)))
    track = report.tracking
    assert report.holds and track is not None and track.holds and track.star is not None
    assert track.derivations == ("general n", "n = 1")
    assert tuple(step.key for step in track.steps) == TRACKING_KEYS
    assert tuple(step.key for step in track.star.steps) == STAR_TRACKING_KEYS
    assert track.star.derivations == (
        "general n, N = 2", "n = 1, N = 2", "general n, N = 3", "n = 1, N = 3",
    )  # fmt: skip
    by_key = {step.key: step for step in track.steps}
    assert by_key["eq20"].expression == "-ė1ᵀ·kv·ė1"
    star = {step.key: step for step in track.star.steps}
    assert star["eq20"].expression == "-ė1ᵀ·kv·ė1"
    # V is eq 14 in the tracking errors, with the object's velocity error ė_y = ẏ − ẏ_d
    assert "ė_yᵀ·Do·ė_y/2" in star["V"].expression
    assert track.premises == TrackingPremises()


def test_tracking_keeps_the_follower_damping_and_the_matrix_kf_extensions():
    for premises in (
        Premises(follower_damping=True),
        Premises(follower_gain="matrix_symmetric_metric", constant_follower_inertia=True),
    ):
        report = derive(premises, dimensions=(1,), star=StarPremises(arms=(3,)))
        assert report.holds and report.tracking is not None and report.tracking.holds
    damped = derive(Premises(follower_damping=True), dimensions=(), star=StarPremises(arms=(3,)))
    assert damped.tracking is not None and damped.tracking.star is not None
    eq20 = {step.key: step for step in damped.tracking.steps}["eq20"].expression
    assert "ė2ᵀ·c·ė2" in eq20 and "kf + 1" in eq20
    star = {step.key: step for step in damped.tracking.star.steps}
    assert "ė3ᵀ·c3·ė3/κ3" in star["eq20"].expression and star["damping"].holds


@pytest.mark.parametrize(
    ("premises", "tracking", "failing", "star_failing", "residual"),
    [
        # without the feed-forward eqs 7, 8 are not eqs 12, 13 in the tracking errors:
        # V̇ keeps −ė1ᵀ(D1 ẍ1d + H1 ẋ1d) and the follower's like term
        (Premises(), TrackingPremises(feed_forward=False),
         {"error_loop", "eq15", "eq20"}, {"error_loop", "eq15", "eq20"}, "ė1ᵀ·D1·ẍ1d"),
        # reference wrenches that disagree with the reference path (eq 16 along the path)
        (Premises(), TrackingPremises(consistent_references=False),
         {"eq19", "eq20"}, {"work", "eq20"}, "Ḟ_d"),
        # a follower damping on ẋ2 brakes the reference motion too
        (Premises(follower_damping=True), TrackingPremises(damping_on_error=False),
         {"error_loop", "eq15", "eq20"}, {"error_loop", "eq15", "eq20"}, "c·ẋ2d"),
        # F_d without the object's inertial wrench: the load-balance work in motion
        (Premises(), TrackingPremises(inertial_wrench=False), set(), {"eq20"}, "ÿ_d"),
        # the shared premises are needed in motion too
        (Premises(skew_symmetry=False), TrackingPremises(),
         {"eq15", "eq20"}, {"eq15", "eq20"}, "H1"),
        (Premises(force_relation=False), TrackingPremises(),
         {"eq19", "eq20"}, {"work", "eq20"}, "ė_f"),
    ],
)  # fmt: skip
def test_dropping_a_tracking_premise_breaks_the_tracking_proof(
    premises, tracking, failing, star_failing, residual
):
    report = derive(premises, dimensions=(1,), star=StarPremises(arms=(2, 3)), tracking=tracking)
    track = report.tracking
    assert track is not None and track.star is not None and not report.holds
    assert {step.key for step in track.failures} == failing
    assert {step.key for step in track.star.failures} == star_failing
    for step in track.failures:
        assert set(step.failed_in) == {"general n", "n = 1"}
    for step in track.star.failures:
        assert set(step.failed_in) == {
            f"{kind}, N = {n}" for kind in ("general n", "n = 1") for n in (2, 3)
        }
    eq20 = [s for s in (*track.steps, *track.star.steps) if s.key == "eq20" and not s.holds]
    assert eq20 and any(residual in s.residual for s in eq20)
    assert set(report.all_failures) >= set(track.failures) | set(track.star.failures)
    with pytest.raises(ProofError, match="tracking"):
        prove(verbose=False, premises=premises, dimensions=(), star=StarPremises(arms=(2,)),
              tracking=tracking)  # fmt: skip


def test_a_tracking_premise_does_not_touch_the_case_at_rest():
    report = derive(
        dimensions=(1,), star=StarPremises(arms=(3,)),
        tracking=TrackingPremises(feed_forward=False, consistent_references=False),
    )  # fmt: skip
    assert report.star is not None and report.tracking is not None
    assert not report.failures and report.star.holds
    assert not report.tracking.holds and not report.holds


# --- what V̇ ≤ 0 does not give for N ≥ 3: convergence --------------------------------------


def test_two_undamped_followers_in_antiphase_keep_v_constant_for_ever():
    """The counterexample of docs/stability.md, exactly: a balanced three-arm 1-D star
    (two equal undamped followers), the leader and the object at rest, the followers
    swinging in antiphase at ω² = (kf + 1) ks / m. Their spring forces cancel on the
    object, so nothing moves the damped leader: the motion solves the closed loop, V̇ = 0
    and V stays at a² ks > 0, for ever."""
    import sympy as sp

    t = sp.Symbol("t", real=True)
    a, m, ks, kappa, kp, kv, m1, mo = sp.symbols("a m ks kappa kp kv m1 mo", positive=True)
    omega = sp.sqrt(kappa * ks / m)  # κ = kf + 1
    x1, y = sp.S.Zero, sp.S.Zero  # the leader and the object at their equilibrium
    x2, x3 = a * sp.cos(omega * t), -a * sp.cos(omega * t)
    # deviations from the equilibrium: e_f,k = ks (y − x_k), e_f,1 = ks1 (y − x1)
    ef1, ef2, ef3 = ks * (y - x1), ks * (y - x2), ks * (y - x3)
    loops = [
        m1 * sp.diff(x1, t, 2) + kv * sp.diff(x1, t) + kp * x1 - ef1,  # eq 12 (the leader)
        m * sp.diff(x2, t, 2) - kappa * ef2,  # eq 13, follower 2 (undamped)
        m * sp.diff(x3, t, 2) - kappa * ef3,  # eq 13, follower 3
        mo * sp.diff(y, t, 2) + (ef1 + ef2 + ef3),  # the object: Do ÿ = −Σ e_f,k
    ]
    assert all(sp.simplify(loop) == 0 for loop in loops)
    lyap = (
        m1 * sp.diff(x1, t) ** 2 / 2 + kp * x1**2 / 2 + mo * sp.diff(y, t) ** 2 / 2
        + sum(m * sp.diff(x, t) ** 2 / (2 * kappa) for x in (x2, x3))
        + sum(f**2 / (2 * ks) for f in (ef1, ef2, ef3))
    )  # fmt: skip
    assert sp.simplify(sp.diff(lyap, t)) == 0
    assert sp.simplify(lyap - a**2 * ks) == 0  # V > 0 for every a ≠ 0: never converges
    # and the proof's V̇ = −ė1ᵀ kv ė1 is zero along it: V̇ ≤ 0 cannot rule it out
    assert sp.diff(x1, t) == 0
