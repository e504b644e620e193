"""tandem.stability.prove: the sympy derivation eq 14 → 15 → 20, and its failures."""

from __future__ import annotations

import pytest

from tandem.errors import InputError, ProofError, TandemError
from tandem.stability import Premises, derive, prove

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
