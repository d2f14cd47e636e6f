"""The fast grasp kernel against brute force (one qhull per set): identical top-k, identical
force-closure counts, and an exact pre-filter that never drops a set the hull test keeps."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gafd_cad.grasp import closure, quality, sets, synthesis
from gafd_cad.grasp.wrench import contact_wrenches, friction_cone, tangents


def soft(mu=0.6, gamma=1.6, L=20.0):
    return SimpleNamespace(model="soft_finger", mu=mu, torsion_lever_mm=gamma, torque_length_mm=L, cone_edges=8,
                           min_contacts=2)


def hard(mu=0.5, L=20.0, m=8):
    return SimpleNamespace(model="hard_finger", mu=mu, torsion_lever_mm=0.0, torque_length_mm=L, cone_edges=m,
                           min_contacts=3)


def blob(rng, n, noise=0.25):
    """Random star-shaped smooth blob: points and inward normals of r = 20 (1 + noise f(dir))."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    c = rng.normal(size=(3, 3))
    r = 20 * (1 + noise * np.tanh(d @ c).sum(axis=1) / 3)
    P = d * r[:, None]
    # inward normal of a bumpy shape: tilt the radial normal randomly (a generic surface)
    N = -(d + 0.3 * rng.normal(size=(n, 3)) * noise)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    return P, N


def compare(P, N, cm, top_k=20, grasp_filter="auto", workers=1):
    com = np.zeros(3)
    rng = np.random.default_rng(0)
    fast = synthesis.synthesize(P, N, com, cm, top_k=top_k, rng=rng, kernel="fast", workers=workers,
                                grasp_filter=grasp_filter)
    brute = synthesis.synthesize(P, N, com, cm, top_k=top_k, rng=rng, kernel="brute", grasp_filter=grasp_filter)
    assert fast.force_closure_sets == brute.force_closure_sets
    assert fast.force_closure_by_type == brute.force_closure_by_type
    assert [r.set_id for r in fast.ranked] == [r.set_id for r in brute.ranked]
    for a, b in zip(fast.ranked, brute.ranked):
        assert a.epsilon == pytest.approx(b.epsilon, rel=1e-9)
        assert a.samples == b.samples and a.type == b.type
    return fast, brute


def test_soft_kernel_matches_brute_force_at_150_points_on_a_blob():
    rng = np.random.default_rng(11)
    P, N = blob(rng, 150)
    fast, brute = compare(P, N, soft(), workers=2)
    assert brute.force_closure_sets > 50
    assert fast.hulls < brute.hulls / 3  # most sets never reach qhull


@pytest.mark.parametrize("seed,mu,gamma", [(1, 0.3, 0.5), (2, 0.6, 1.6), (3, 1.0, 3.0), (4, 0.15, 0.1)])
def test_soft_kernel_matches_brute_force_random(seed, mu, gamma):
    rng = np.random.default_rng(seed)
    P, N = blob(rng, 60, noise=0.4)
    compare(P, N, soft(mu, gamma), top_k=30)


def test_soft_kernel_type_filter_matches_brute_force():
    rng = np.random.default_rng(5)
    P, N = blob(rng, 60, noise=0.4)
    N[::3] *= -1  # some inward-facing walls, as inside a cavity: internal sets appear
    fast, brute = compare(P, N, soft(), grasp_filter="internal")
    assert brute.force_closure_by_type["internal"] > 0
    assert all(r.type == "internal" for r in fast.ranked)


@pytest.mark.parametrize("seed,mu", [(1, 0.3), (2, 0.6)])
def test_hard_kernel_matches_brute_force(seed, mu):
    rng = np.random.default_rng(seed)
    P, N = blob(rng, 34, noise=0.2)
    fast, brute = compare(P, N, hard(mu))
    assert brute.force_closure_sets > 10


def _pairs_on_cone_boundary(rng, count, mu, gamma, spread):
    """Pairs whose contact line sits within ``spread`` rad of the friction cone's edge at both ends."""
    P, N = [], []
    alpha = np.arctan(mu)
    for _ in range(count):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        dist = rng.uniform(5, 60)
        p1 = rng.normal(size=3) * 10
        p2 = p1 + dist * d
        ns = []
        for sign in (1.0, -1.0):
            ang = alpha + rng.uniform(-spread, spread)
            axis = np.cross(d, rng.normal(size=3))
            axis /= np.linalg.norm(axis)
            v = sign * d
            # rotate v about axis by ang (Rodrigues)
            v = v * np.cos(ang) + np.cross(axis, v) * np.sin(ang) + axis * (axis @ v) * (1 - np.cos(ang))
            ns.append(v)
        if rng.random() < 0.3:  # internal pairs too
            ns = [-ns[0], -ns[1]]
        P += [p1, p2]
        N += ns
    return np.array(P), np.array(N)


@pytest.mark.parametrize("mu,gamma", [(0.6, 1.6), (0.3, 2.5), (1.2, 0.3)])
def test_soft_prefilter_exact_near_cone_boundary(mu, gamma):
    rng = np.random.default_rng(42)
    P, N = _pairs_on_cone_boundary(rng, 700, mu, gamma, spread=0.08)
    i = np.arange(0, len(P), 2)
    j = i + 1
    T1, T2 = tangents(N)
    decided, fc = closure.soft_pair_fc(P, N, T1, T2, i, j, mu, gamma)
    B = contact_wrenches(P, N, np.zeros(3), "soft_finger", mu=mu, torque_length=30.0, torsion_lever=gamma)
    hull = np.array([quality.hull_epsilon(B[[a, b]].reshape(-1, 6)) > 0 for a, b in zip(i, j)])
    assert 50 < hull.sum() < len(hull) - 50  # the test really straddles the boundary
    # the necessary filter never drops a set the hull keeps; every decision equals the hull's
    assert np.all(hull[decided] == fc[decided])
    assert decided.mean() > 0.95


@pytest.mark.parametrize("mu", [0.25, 0.6])
def test_hard_prefilter_exact_near_boundary(mu):
    rng = np.random.default_rng(3)
    # triples on a sphere of nearly great circles, with normals tilted out of the plane near atan(mu)
    tris, P, N = [], [], []
    for t in range(500):
        ang = rng.uniform(0, 2 * np.pi) + np.array([0, 2, 4]) * np.pi / 3 + rng.uniform(-0.7, 0.7, size=3)
        pts = np.c_[np.cos(ang), np.sin(ang), np.zeros(3)] * 20 + np.array([0, 0, rng.uniform(-2, 2)])
        tilt = rng.uniform(0, np.arctan(mu) + 0.05, size=3)
        n = -np.c_[np.cos(ang) * np.cos(tilt), np.sin(ang) * np.cos(tilt), np.sin(tilt) * rng.choice([-1, 1], 3)]
        P.append(pts)
        N.append(n)
        tris.append([3 * t, 3 * t + 1, 3 * t + 2])
    P, N, tris = np.vstack(P), np.vstack(N), np.array(tris)
    T1, T2 = tangents(N)
    E = friction_cone(N, T1, T2, mu, 8)
    decided, fc = closure.hard_triple_fc(P, N, E, tris, mu)
    B = contact_wrenches(P, N, np.zeros(3), "hard_finger", mu=mu, torque_length=20.0, cone_edges=8)
    hull = np.array([quality.hull_epsilon(B[t].reshape(-1, 6)) > 0 for t in tris])
    assert 20 < hull.sum() < len(hull) - 20
    assert np.all(hull[decided] == fc[decided])
    assert decided.mean() > 0.95


def test_set_ids_are_lexicographic_ranks():
    for n, k in [(7, 2), (9, 3), (8, 4)]:
        c = sets.all_combinations(n, k)
        assert np.array_equal(sets.lex_rank(c, n), np.arange(1, len(c) + 1))


def test_sampled_sets_are_distinct_and_sorted():
    c = sets.sample_combinations(40, 3, 500, np.random.default_rng(1))
    r = sets.lex_rank(c, 40)
    assert len(c) == 500 and np.all(np.diff(r) > 0)
    assert np.all(np.diff(c, axis=1) > 0)


def test_budget_sampling_is_reported():
    rng = np.random.default_rng(8)
    P, N = blob(rng, 40)
    s = synthesis.synthesize(P, N, np.zeros(3), soft(), rng=np.random.default_rng(0), budget=300, kernel="fast",
                             workers=1)
    assert s.sampled and s.sets_considered == 300 and s.sets_total == 780
