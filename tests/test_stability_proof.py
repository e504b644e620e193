"""tandem.stability.prove: the sympy derivation eq 14 → 15 → 20, and its failures."""

from __future__ import annotations

import pytest

from tandem.errors import InputError, ProofError, TandemError
from tandem.stability import Premises, StarPremises, derive, prove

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
    report = derive(premises, dimensions=(1, 2))
    assert not report.holds
    assert {step.key for step in report.failures} == failing
    for step in report.failures:
        assert "general n" in step.failed_in and "n = 2" in step.failed_in
        assert ("n = 1" in step.failed_in) == fails_in_1d
        assert step.residual != "0"
    with pytest.raises(ProofError, match="does not hold") as info:
        prove(verbose=False, premises=premises, dimensions=())
    assert info.value.report is not None and not info.value.report.holds
    assert isinstance(info.value, TandemError)


def test_residual_of_missing_skew_symmetry_is_the_coriolis_term():
    report = derive(Premises(skew_symmetry=False), dimensions=())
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
    report = prove(verbose=False, premises=premises, dimensions=(1, 2))
    assert report.holds


def test_follower_damping_appears_in_eq20():
    report = prove(verbose=False, premises=Premises(follower_damping=True), dimensions=())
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


# --- the N-arm object (a star of wrist springs, issue 8) ---------------------------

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
    report = derive(dimensions=(), star=StarPremises(load_balance=False))
    assert not report.holds and report.star is not None
    failures = {step.key: step for step in report.star.failures}
    assert set(failures) == {"eq20"}
    assert failures["eq20"].residual == "δᵀ·ẏ"  # ẏᵀ(w − Σ G_k F_d,k)
    assert set(failures["eq20"].failed_in) == {
        f"{kind}, N = {n}" for kind in ("general n", "n = 1") for n in (2, 3, 4)
    }
    with pytest.raises(ProofError, match="eq 20, star"):
        prove(verbose=False, dimensions=(), star=StarPremises(load_balance=False))


@pytest.mark.parametrize("kf", [-1.0, -1.5, -3.0])
def test_star_with_one_follower_at_kf_le_minus_one_fails(kf):
    star = StarPremises(arms=(3,), follower_kf=(None, kf))
    report = derive(dimensions=(), star=star)
    assert not report.holds and report.star is not None
    failed = {step.key for step in report.star.failures}
    assert "V_definite" in failed
    definite = {step.key: step for step in report.star.steps}["V_definite"]
    assert "follower 3" in definite.residual
    with pytest.raises(ProofError, match="does not hold"):
        prove(verbose=False, dimensions=(), star=star)


@pytest.mark.parametrize(
    "premises", [Premises(skew_symmetry=False), Premises(force_relation=False)]
)
def test_star_needs_the_shared_premises_too(premises):
    report = derive(premises, dimensions=(), star=StarPremises(arms=(2, 3)))
    assert report.star is not None and not report.star.holds
    assert "eq20" in {step.key for step in report.star.failures}


def test_star_premises_refuse_bad_arm_counts():
    with pytest.raises(InputError, match=r"2\.\.8"):
        StarPremises(arms=(1,))
