"""Independent reference formulas for the tandem.load tests (and tests of the references).

Nothing here imports tandem.load: the grasp matrix, the eq 31 split and the energies are
written again from the paper and DESIGN.md, so that the library is checked against a
second derivation rather than against itself.
"""

from __future__ import annotations

import numpy as np

G_WORLD = np.array([0.0, 0.0, -9.81])


def skew(r: np.ndarray) -> np.ndarray:
    """[r ×]."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def block(r: np.ndarray | None) -> np.ndarray:
    """W_k of eq 29 (identity for eq 28)."""
    w = np.eye(6)
    if r is not None:
        w[3:, :3] = skew(r)
    return w


def grasp(offsets: np.ndarray | None, arms: int = 2) -> np.ndarray:
    """W = [W_1 … W_N]."""
    if offsets is None:
        return np.hstack([np.eye(6)] * arms)
    return np.hstack([block(r) for r in offsets])


def split_ref(
    f_o: np.ndarray, theta: float, f_i: np.ndarray | None, offsets: np.ndarray | None
) -> np.ndarray:
    """Eq 31: F_1 = θ W_1⁻¹F_o + F_i, F_2 = (1−θ) W_2⁻¹F_o − W_2⁻¹W_1 F_i."""
    w1 = block(None if offsets is None else offsets[0])
    w2 = block(None if offsets is None else offsets[1])
    f_i = np.zeros(6) if f_i is None else f_i
    f1 = theta * np.linalg.solve(w1, f_o) + f_i
    f2 = (1.0 - theta) * np.linalg.solve(w2, f_o) - np.linalg.solve(w2, w1 @ f_i)
    return np.array([f1, f2])


def torques_ref(bs, js, wrenches) -> list[np.ndarray]:
    """Eq 32/33: τ_k = B_k − J_kᵀ F_k."""
    return [b - j.T @ f for b, j, f in zip(bs, js, wrenches, strict=True)]


def energy_ref(bs, js, wrenches, weights=None) -> float:
    """Σ τ_kᵀ Q_k τ_k."""
    taus = torques_ref(bs, js, wrenches)
    if weights is None:
        return float(sum(t @ t for t in taus))
    return float(sum(t @ q @ t for t, q in zip(taus, weights, strict=True)))


def theta_energy(bs, js, f_o, theta, f_i=None, offsets=None, weights=None) -> float:
    """The two-arm energy E(θ) of eq 36, through the reference split."""
    return energy_ref(bs, js, split_ref(f_o, theta, f_i, offsets), weights)


def random_arms(rng: np.random.Generator, sizes, *, bias_scale: float = 10.0):
    """Biases [N m] and world-aligned Jacobians of a realistic scale (≈ 0.1–1 m)."""
    bs = [rng.normal(0.0, bias_scale, n) for n in sizes]
    js = []
    for n in sizes:
        j = rng.normal(0.0, 0.4, (6, n))
        j[3:] = rng.normal(0.0, 1.0, (3, n))  # angular rows are O(1)
        js.append(j)
    return bs, js


def random_wrench(rng: np.random.Generator, scale: float = 30.0) -> np.ndarray:
    return np.concatenate([rng.normal(0.0, scale, 3), rng.normal(0.0, scale / 5, 3)])


def random_spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n) * 0.1


def rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


# --- the references themselves -------------------------------------------------------


def test_reference_grasp_moves_wrenches_to_the_reference_point():
    rng = np.random.default_rng(0)
    r = rng.normal(size=3)
    f = rng.normal(size=3)
    w = block(r) @ np.concatenate([f, np.zeros(3)])
    np.testing.assert_allclose(w[3:], np.cross(r, f))


def test_reference_split_sums_to_the_object_wrench():
    rng = np.random.default_rng(1)
    offsets = rng.normal(size=(2, 3))
    f_o, f_i = random_wrench(rng), random_wrench(rng)
    f = split_ref(f_o, 0.3, f_i, offsets)
    np.testing.assert_allclose(grasp(offsets) @ f.reshape(-1), f_o, atol=1e-12)
