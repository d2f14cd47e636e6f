"""The analytic oracles of ../shared/reference/grasp_model.md and the model's invariances."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gafd_cad.grasp.quality import NOT_FC, hull_epsilon, linf_epsilon, rank6
from gafd_cad.grasp.wrench import contact_wrenches, soft_samples, tangents

EZ = np.array([0.0, 0.0, 1.0])


def eps_of(points, inward, model, mu=0.0, L=1.0, m=8, gamma=0.0, t1=None, com=(0, 0, 0)):
    W = contact_wrenches(np.asarray(points, float), np.asarray(inward, float), np.asarray(com, float), model,
                         mu=mu, torque_length=L, cone_edges=m, torsion_lever=gamma, t1=t1)
    return hull_epsilon(W.reshape(-1, 6))


# ---------------------------------------------------------------- oracle 1: pure point sets
def test_axis_cross_epsilon():
    E = np.eye(6)
    assert hull_epsilon(np.vstack([E, -E])) == pytest.approx(1 / np.sqrt(6), abs=1e-12)


def test_hypercube_vertices_epsilon():
    W = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    assert hull_epsilon(W) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("R", [0.5, 1.0, 3.0])
def test_regular_simplex_epsilon(R):
    # vertices of the standard simplex in R^7, centred and scaled to circumradius R, in a 6-D basis
    V = np.eye(7) - 1.0 / 7
    basis = np.linalg.svd(V)[2][:6]
    S = V @ basis.T
    S *= R / np.linalg.norm(S[0])
    assert hull_epsilon(S) == pytest.approx(R / 6, abs=1e-12)


# ---------------------------------------------------------------- oracle 2: frictionless cube
def cube_contacts(b=0.5):
    pts, ns = [], []
    for i in range(3):
        for s in (1, -1):
            for t in (b, -b):
                q = np.zeros(3)
                q[i], q[(i + 1) % 3] = s, t
                n = np.zeros(3)
                n[i] = -s
                pts.append(q)
                ns.append(n)
    return np.array(pts), np.array(ns)


@pytest.mark.parametrize("lam", [1.0, 0.5, 3.0])
def test_frictionless_cube(lam):
    b = 0.5
    k = lam * b
    P, N = cube_contacts(b)
    W = contact_wrenches(P, N, np.zeros(3), "frictionless", mu=0.0, torque_length=1 / lam)
    assert hull_epsilon(W.reshape(-1, 6)) == pytest.approx(min(1, k) / np.sqrt(3), abs=1e-12)
    assert linf_epsilon(list(W)) == pytest.approx(2 * k / np.sqrt(1 + k * k), abs=1e-12)


def test_frictionless_cube_lambda_one_values():
    P, N = cube_contacts()
    W = contact_wrenches(P, N, np.zeros(3), "frictionless", mu=0.0, torque_length=1.0)
    assert hull_epsilon(W.reshape(-1, 6)) == pytest.approx(0.2886751, abs=5e-8)
    assert linf_epsilon(list(W)) == pytest.approx(0.8944272, abs=5e-8)


@pytest.mark.parametrize("drop", range(12))
def test_frictionless_cube_minus_one_contact_is_not_fc(drop):
    P, N = cube_contacts()
    keep = [i for i in range(12) if i != drop]
    assert eps_of(P[keep], N[keep], "frictionless") == NOT_FC


# ---------------------------------------------------------------- oracle 3: antipodal sphere
ANTI_P = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
ANTI_N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.0, 3.0])
@pytest.mark.parametrize("model", ["frictionless", "hard_finger"])
def test_two_antipodal_rigid_contacts_never_fc(model, mu):
    assert eps_of(ANTI_P, ANTI_N, model, mu=mu, t1=EZ) == NOT_FC


def test_two_antipodal_soft_contacts_epsilon():
    e = eps_of(ANTI_P, ANTI_N, "soft_finger", mu=0.5, gamma=0.2, t1=EZ)
    assert e == pytest.approx(0.0994798, abs=5e-8)


# ---------------------------------------------------------------- oracle 4: three hard fingers
@pytest.mark.parametrize("mu,expected", [(0.2, 0.1037173), (0.5, 0.2759252), (1.0, 0.5546945)])
def test_three_hard_fingers_on_equator(mu, expected):
    a = np.radians([0, 120, 240])
    P = np.c_[np.cos(a), np.sin(a), np.zeros(3)]
    assert eps_of(P, -P, "hard_finger", mu=mu, t1=EZ) == pytest.approx(expected, abs=5e-8)


def test_three_frictionless_fingers_on_equator_not_fc():
    a = np.radians([0, 120, 240])
    P = np.c_[np.cos(a), np.sin(a), np.zeros(3)]
    assert eps_of(P, -P, "hard_finger", mu=0.0, t1=EZ) == NOT_FC


# ---------------------------------------------------------------- oracle 5: properties
def random_sphere_contacts(rng, k):
    P = rng.normal(size=(k, 3))
    P /= np.linalg.norm(P, axis=1, keepdims=True)
    return P, -P


def test_six_frictionless_contacts_never_fc():
    rng = np.random.default_rng(1)
    for _ in range(50):
        P = rng.normal(size=(6, 3))
        N = rng.normal(size=(6, 3))
        N /= np.linalg.norm(N, axis=1, keepdims=True)
        assert eps_of(P, N, "frictionless") == NOT_FC


def test_two_hard_fingers_never_fc():
    rng = np.random.default_rng(2)
    for _ in range(50):
        P, N = random_sphere_contacts(rng, 2)
        assert eps_of(P, N, "hard_finger", mu=float(rng.uniform(0.1, 2.0))) == NOT_FC


def test_epsilon_grows_with_cone_edges_for_nested_cones():
    a = np.radians([0, 120, 240])
    P = np.c_[np.cos(a), np.sin(a), np.zeros(3)]
    values = [eps_of(P, -P, "hard_finger", mu=0.5, m=m, t1=EZ) for m in (4, 8, 16, 32, 64)]
    assert all(b > a for a, b in zip(values, values[1:]))


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


@pytest.mark.parametrize("model,k", [("soft_finger", 2), ("hard_finger", 3)])
def test_epsilon_invariant_under_rigid_motion_order_and_scale(model, k):
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(200):
        P, N = random_sphere_contacts(rng, k)
        P = P * 30.0
        com = rng.normal(size=3)
        t1 = tangents(N)[0]
        kw = dict(mu=0.6, gamma=1.5, m=8)
        e0 = eps_of(P, N, model, L=35.0, t1=t1, com=com, **kw)
        if e0 == NOT_FC:
            continue
        found += 1
        R, t = _random_rotation(rng), rng.normal(size=3) * 100
        # moving the whole grasp moves the tangents with it
        e1 = eps_of(P @ R.T + t, N @ R.T, model, L=35.0, t1=t1 @ R.T, com=R @ com + t, **kw)
        perm = rng.permutation(k)
        e2 = eps_of(P[perm], N[perm], model, L=35.0, t1=t1[perm], com=com, **kw)
        s = 2.5
        e3 = eps_of(P * s, N, model, L=35.0 * s, t1=t1, com=com * s, mu=0.6, gamma=1.5 * s, m=8)
        assert e1 == pytest.approx(e0, rel=1e-9)
        assert e2 == pytest.approx(e0, rel=1e-9)
        assert e3 == pytest.approx(e0, rel=1e-9)
    assert found >= 5


def test_rank_check_refuses_flat_sets_before_qhull():
    # a rank-5 set (two hard contacts) would make qhull without joggle raise QH6154
    W = contact_wrenches(ANTI_P, ANTI_N, np.zeros(3), "hard_finger", mu=0.5, torque_length=1.0, t1=EZ)
    assert not rank6(W.reshape(-1, 6))
    assert hull_epsilon(W.reshape(-1, 6)) == NOT_FC


def test_soft_samples_and_tangent_convention():
    s = soft_samples()
    assert s.shape == (20, 3)
    assert np.allclose(np.linalg.norm(s, axis=1), 1.0)
    n = np.array([[1.0, 0, 0], [0, 0, 1.0], [0.6, 0.8, 0]])
    t1, t2 = tangents(n)
    assert np.allclose(t1[0], np.cross(n[0], [0, 1, 0]))  # |n . e_x| > 0.9 uses e_y
    assert np.allclose(t1[1], np.cross(n[1], [1, 0, 0]))
    assert np.allclose(np.einsum("ij,ij->i", t1, n), 0) and np.allclose(np.einsum("ij,ij->i", t2, n), 0)
