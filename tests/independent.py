"""An implementation of the reference's wrench model and epsilon written apart from
gafd_cad's (grasp_model.md, "Wrenches"), to check the project's numbers independently."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def frame(n):
    a = np.array([0.0, 1.0, 0.0]) if abs(n[0]) > 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = np.cross(n, a)
    t1 = t1 / np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def wrenches(p, n_in, c, model, mu, L, m=8, gamma=0.0, t1=None):
    p, n_in, c = (np.asarray(v, dtype=float) for v in (p, n_in, c))
    if t1 is None:
        t1, t2 = frame(n_in)
    else:
        t1 = np.asarray(t1, dtype=float)
        t2 = np.cross(n_in, t1)
    r = p - c
    out = []
    if model == "frictionless":
        out.append(np.concatenate([n_in, np.cross(r, n_in) / L]))
    elif model == "hard_finger":
        for j in range(m):
            th = 2 * np.pi * j / m
            f = n_in + mu * (np.cos(th) * t1 + np.sin(th) * t2)
            out.append(np.concatenate([f, np.cross(r, f) / L]))
    elif model == "soft_finger":
        for lat, cnt in ((90, 1), (45, 5), (0, 8), (-45, 5), (-90, 1)):
            phi = np.radians(lat)
            for k in range(cnt):
                th = 2 * np.pi * k / cnt
                a, b, cc = np.cos(th) * np.cos(phi), np.sin(th) * np.cos(phi), np.sin(phi)
                f = n_in + mu * (a * t1 + b * t2)
                out.append(np.concatenate([f, (np.cross(r, f) + mu * gamma * cc * n_in) / L]))
    return np.array(out)


def epsilon(W):
    """Ferrari-Canny epsilon, 0.0 when the wrench set is flat or misses the origin."""
    W = np.asarray(W, dtype=float)
    s = np.linalg.svd(W, compute_uv=False)
    if s[5] <= 1e-9 * s[0]:
        return 0.0
    e = float(np.min(-ConvexHull(W).equations[:, -1]))
    return e if e > 1e-9 * np.max(np.linalg.norm(W, axis=1)) else 0.0
