"""First-order form closure: frictionless contacts that hold the part whatever the friction.

Frictionless contact wrenches w_i = [n_i; (r_i x n_i) / L] (unit inward normals n_i at r_i from
the centre of mass) give first-order form closure iff they positively span R^6 (Murray, Li &
Sastry, Prop. 5.2 and 5.4): the wrench matrix W has rank 6 and some strictly positive combination of
its columns is zero,

    W lambda = 0,   lambda >= 1   (feasible: a linear program, HiGHS through scipy's ``linprog``).

With lambda >= 1 rather than > 0 the system is homogeneous, so scaling makes the two the same.
The LP gives the verdict; ``margin`` says how deep inside it is: the largest t with
W lambda = 0, lambda >= t, sum(lambda) = 1 (0 on the boundary of form closure and outside it).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from ..tolerances import TOL, Tolerances


def frictionless_wrenches(points: np.ndarray, inward: np.ndarray, com: np.ndarray, torque_length: float) -> np.ndarray:
    """(k, 6) wrenches of frictionless contacts (unit inward normals)."""
    P, N = np.atleast_2d(np.asarray(points, dtype=float)), np.atleast_2d(np.asarray(inward, dtype=float))
    return np.hstack([N, np.cross(P - np.asarray(com, dtype=float), N) / float(torque_length)])


def margin(W: np.ndarray, tol: Tolerances = TOL) -> float:
    """The largest t with sum_i lambda_i w_i = 0, lambda_i >= t, sum lambda = 1 (W (k, 6)); 0 when
    the rank is short of 6 or no strictly positive combination exists."""
    W = np.atleast_2d(np.asarray(W, dtype=float))
    k = len(W)
    if k < 7:
        return 0.0
    s = np.linalg.svd(W, compute_uv=False)
    if s[5] <= tol.rank_rel * s[0]:
        return 0.0
    # variables (lambda_1 .. lambda_k, t): max t
    c = np.zeros(k + 1)
    c[k] = -1.0
    A_eq = np.vstack([np.hstack([W.T, np.zeros((6, 1))]), np.r_[np.ones(k), 0.0][None]])
    b_eq = np.r_[np.zeros(6), 1.0]
    A_ub = np.hstack([-np.eye(k), np.ones((k, 1))])  # t - lambda_i <= 0
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(k), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * k + [(None, None)],
                  method="highs")
    if res.status != 0:
        return 0.0
    t = float(res.x[k])
    return t if t > tol.epsilon_rel / k else 0.0


def is_form_closure(W: np.ndarray, tol: Tolerances = TOL) -> bool:
    """The frictionless wrenches ``W`` (k, 6) positively span R^6."""
    return margin(W, tol) > 0.0


__all__ = ["frictionless_wrenches", "is_form_closure", "margin"]
