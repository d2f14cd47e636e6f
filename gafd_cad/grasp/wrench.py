"""Contact wrenches, exactly as ``../shared/reference/grasp_model.md`` defines them.

Per contact: point p (mm), inward unit normal n (minus the B-rep outward normal), centre of
mass c, r = p - c.  Unit normal force on every wrench; w = [f ; tau / L].

Because a contact's wrenches depend on that contact only, they are built once per sampled
point, ``(n_points, w, 6)``; a grasp set's wrench matrix is the stack of its points' blocks.
"""

from __future__ import annotations

import numpy as np

from ..kinds import ContactKind

#: latitudes (deg) and longitude counts sampling the coupled soft-finger limit surface
SOFT_LATITUDES = ((90.0, 1), (45.0, 5), (0.0, 8), (-45.0, 5), (-90.0, 1))


def tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference tangent convention: a = e_x unless |n . e_x| > 0.9, then e_y;
    t1 = normalize(n x a); t2 = n x t1.

    n : (k, 3) unit inward normals -> t1, t2 : (k, 3)
    """
    n = np.atleast_2d(n)
    a = np.zeros_like(n)
    use_y = np.abs(n[:, 0]) > 0.9
    a[~use_y, 0] = 1.0
    a[use_y, 1] = 1.0
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return t1, t2


def soft_samples() -> np.ndarray:
    """(20, 3) points (a, b, c) on the unit sphere of the coupled soft-finger model."""
    out = []
    for lat, count in SOFT_LATITUDES:
        phi = np.radians(lat)
        for k in range(count):
            th = 2.0 * np.pi * k / count
            out.append((np.cos(th) * np.cos(phi), np.sin(th) * np.cos(phi), np.sin(phi)))
    return np.array(out)


def friction_cone(n: np.ndarray, t1: np.ndarray, t2: np.ndarray, mu: float, m: int) -> np.ndarray:
    """The m edges of each contact's inscribed friction cone, theta_j = 2 pi j / m:
    n + mu (cos theta_j t1 + sin theta_j t2).  n, t1, t2 : (k, 3) -> (k, m, 3)."""
    th = 2.0 * np.pi * np.arange(m) / m
    return n[:, None, :] + mu * (np.cos(th)[None, :, None] * t1[:, None, :] + np.sin(th)[None, :, None] * t2[:, None, :])


def contact_wrenches(points: np.ndarray, inward: np.ndarray, com: np.ndarray, model: str, *, mu: float,
                     torque_length: float, cone_edges: int = 8, torsion_lever: float = 0.0,
                     t1: np.ndarray | None = None) -> np.ndarray:
    """Wrench blocks of contacts.

    points : (k, 3) contact points (mm); inward : (k, 3) unit inward normals;
    com : (3,) centre of mass; ``t1`` (k, 3) overrides the tangent convention (the oracles
    fix t1 = +e_z), t2 = n x t1.
    Returns (k, w, 6) with w = 1 (frictionless), ``cone_edges`` (hard) or 20 (soft).
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    n = np.atleast_2d(np.asarray(inward, dtype=float))
    r = p - np.asarray(com, dtype=float)
    if t1 is None:
        t1, t2 = tangents(n)
    else:
        t1 = np.broadcast_to(np.asarray(t1, dtype=float), n.shape)
        t2 = np.cross(n, t1)
    L = float(torque_length)
    if model == "frictionless":
        f = n[:, None, :]
        tau = np.cross(r, n)[:, None, :]
    elif model == "hard_finger":
        f = friction_cone(n, t1, t2, mu, cone_edges)
        tau = np.cross(r[:, None, :], f)
    elif model == "soft_finger":
        s = soft_samples()
        a, b, c = s[:, 0], s[:, 1], s[:, 2]
        f = n[:, None, :] + mu * (a[None, :, None] * t1[:, None, :] + b[None, :, None] * t2[:, None, :])
        tau = np.cross(r[:, None, :], f) + (mu * torsion_lever) * c[None, :, None] * n[:, None, :]
    else:
        raise ValueError(f"unknown contact model {model!r}")
    return np.concatenate([f, tau / L], axis=2)


def model_wrenches(contact, points: np.ndarray, inward: np.ndarray, com: np.ndarray,
                   model: ContactKind | None = None) -> np.ndarray:
    """(k, w, 6) wrench blocks of contacts under a ContactModel's settings, or under ``model``
    (frictionless: the form-closure test of the same contacts)."""
    m = contact.model if model is None else ContactKind(model)
    return contact_wrenches(points, inward, com, m, mu=0.0 if m == ContactKind.FRICTIONLESS else contact.mu,
                            torque_length=contact.torque_length_mm, cone_edges=contact.cone_edges,
                            torsion_lever=contact.torsion_lever_mm)
