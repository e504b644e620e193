"""The public facade: __all__ is pinned, every name resolves, import stays light."""

from __future__ import annotations

import subprocess
import sys

import tandem

PUBLIC = {
    "ArmDynamics", "ArmModel", "Certificate", "Distribution", "Follower", "Leader",
    "OpSpace", "Results", "Scenario", "Sensor", "TandemError", "Team", "__version__",
    "certify", "distribute", "errors", "from_urdf", "grasp_matrix", "identify_load",
    "internal_basis", "joint_torques", "load_scenario", "lyapunov",
    "optimal_shares", "optimal_split", "optimal_theta", "parse_scenario", "prove", "run_scenario",
    "simulate", "split",
}  # fmt: skip


def test_all_is_pinned() -> None:
    assert set(tandem.__all__) == PUBLIC


def test_every_public_name_resolves() -> None:
    for name in tandem.__all__:
        assert getattr(tandem, name) is not None, name


def test_unknown_attribute_is_an_attribute_error() -> None:
    try:
        tandem.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("expected AttributeError")


def test_import_tandem_does_not_load_the_heavy_engines() -> None:
    code = (
        "import sys, tandem; "
        "print(sorted(m for m in ('pinocchio', 'mujoco', 'sympy', 'scipy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_error_is_a_tandem_error() -> None:
    for name in tandem.errors.__all__:
        cls = getattr(tandem.errors, name)
        assert issubclass(cls, tandem.TandemError), name


def test_py_typed_is_shipped() -> None:
    from importlib.resources import files

    assert files("tandem").joinpath("py.typed").is_file()


def test_tandem_load_is_always_the_load_subpackage() -> None:
    # a facade name must not share its name with a subpackage: importing the subpackage
    # would silently replace it
    import importlib
    import pkgutil

    for name in {m.name for m in pkgutil.iter_modules(tandem.__path__)} & set(tandem.__all__):
        assert getattr(tandem, name) is importlib.import_module(f"tandem.{name}"), name
    assert importlib.import_module("tandem.load") is tandem.load
