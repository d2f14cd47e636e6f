"""Upper bounds of the Ferrari-Canny epsilon for a best-first search (grasp_model.md: for any
unit direction u, max_i u . w_i >= epsilon): cheap fixed directions and the weak direction of
each set in closed form, then tighter ones by ray shooting (:mod:`.raylp`)."""

from __future__ import annotations

import numpy as np

from ..kinds import ContactKind
from ..vec import unit
from .raylp import ray_bounds
from .wrench import soft_samples

#: sets whose ray bound fixes the first threshold, and sets per batch of ray bounds
RAY_BLOCK = 8_000
RAY_CHUNK = 4_000


def directions(seed: int = 12345, extra: int = 52) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = rng.normal(size=(extra, 6))
    return np.vstack([np.eye(6), -np.eye(6), unit(r)])


def upper_bounds(blocks: np.ndarray, combos: np.ndarray, U: np.ndarray, P: np.ndarray, com: np.ndarray,
                 L: float, support: np.ndarray | None = None, contact=None, N=None, T1=None, T2=None) -> np.ndarray:
    """Upper bounds of epsilon: min over directions u of max over the set's wrenches of u . w.

    ``support`` (n, D) holds each point's max over its wrenches for the fixed directions ``U``.
    Pairs also use the twist about their contact line (power f . (d x (c - p_1)) + d . tau):
    contact forces on the line do no work in it, only the torsions do, which makes it the weak
    direction of two soft contacts.  Its support is evaluated in each contact's frame:
    u . w = n . v + mu (a t1 . v + b t2 . v) + (mu gamma / L) c (beta . n), maximised over the
    20 limit-surface samples (a, b, c), with v = alpha + beta x r / L and u = (alpha, beta).
    """
    if support is None:
        support = np.max(np.einsum("nwk,dk->nwd", blocks, U), axis=1)
    ub = np.max(support[combos], axis=1).min(axis=1)
    if combos.shape[1] == 2 and contact is not None and contact.model == ContactKind.SOFT:
        i, j = combos[:, 0], combos[:, 1]
        d = unit(P[j] - P[i])
        alpha = np.cross(d, com[None, :] - P[i])
        beta = L * d
        norm = np.sqrt(np.einsum("sk,sk->s", alpha, alpha) + L * L)
        S = soft_samples()
        mu, mg = contact.mu, contact.mu * contact.torsion_lever_mm / L
        for sgn in (1.0, -1.0):
            best = None
            for c in (i, j):
                r = P[c] - com[None, :]
                v = sgn * (alpha + np.cross(beta, r) / L)
                base = np.einsum("sk,sk->s", N[c], v)
                dirs = np.column_stack([mu * np.einsum("sk,sk->s", T1[c], v), mu * np.einsum("sk,sk->s", T2[c], v),
                                        sgn * mg * np.einsum("sk,sk->s", beta, N[c])])
                val = base + (dirs @ S.T).max(axis=1)
                best = val if best is None else np.maximum(best, val)
            ub = np.minimum(ub, best / norm)
    elif combos.shape[1] == 3:
        # three contacts: the friction-limited directions, a push along the normal of their plane
        # and the twist about it through the point their normals aim at (the centroid here)
        a, b, c = combos[:, 0], combos[:, 1], combos[:, 2]
        nu = unit(np.cross(P[b] - P[a], P[c] - P[a]))
        q = (P[a] + P[b] + P[c]) / 3.0
        W = blocks[combos].reshape(len(combos), -1, 6)
        zero = np.zeros_like(nu)
        twist = unit(np.concatenate([np.cross(nu, com[None, :] - q), L * nu], axis=1))
        for u in (np.concatenate([nu, zero], axis=1), twist):
            for sgn in (1.0, -1.0):
                ub = np.minimum(ub, np.einsum("swk,sk->sw", W, sgn * u).max(axis=1))
    return ub


def ray_refine(blocks, combos, ub0, U, P, com, L, support: np.ndarray) -> np.ndarray:
    """Tighter bounds by ray shooting (:mod:`raylp`): two soft contacts along the twist about
    their line (both senses); three contacts along the best fixed direction, then along the
    facet normal found.  ``support`` (n, D): each point's max over its wrenches for ``U``."""
    W = blocks[combos].reshape(len(combos), -1, 6)
    if combos.shape[1] == 2:
        i, j = combos[:, 0], combos[:, 1]
        d = unit(P[j] - P[i])
        u = unit(np.concatenate([np.cross(d, com[None, :] - P[i]), L * d], axis=1))
        rb = np.minimum(ray_bounds(W, u), ray_bounds(W, -u))
    else:
        h = support[combos].max(axis=1)  # (s, D): each set's max of u . w for the fixed directions
        u = U[np.argmin(h, axis=1)]
        rb = ray_bounds(W, u, iterations=2)
    return np.minimum(ub0, rb)
