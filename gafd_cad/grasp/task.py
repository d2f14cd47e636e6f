"""The grip force a grasp set needs against given disturbance wrenches: the part's weight, the
robot's acceleration, a shake.

A disturbance is the wrench the part feels at its centre of mass (its weight m g, the inertial
force -m a of an accelerating hand): a pure force there, so any lever between the contacts and the
centre of mass shows up as torque the contacts must balance.  With each contact wrench of the run's
contact model carrying unit normal force (:mod:`.wrench`: friction cone edges, and for soft
contacts the torsional friction mu gamma about the normal), the least grip force F is the linear
program

    min F   s.t.   G lambda = -d,   sum of lambda over each jaw's contacts <= F,   lambda >= 0

(one jaw presses all its contacts with F between them; HiGHS through scipy's ``linprog``).  For two
soft contacts on a line at distance d from the centre of mass, across a weight W, the coupled
soft-finger limit surface gives the hand rule F = W / (2 mu) sqrt(1 + (d / gamma)^2): the torque W d
of the weight about the contact line, which only the contacts' torsional friction mu gamma F
resists, on top of the weight's slip; the LP's sampled limit surface is inscribed in it, so the LP
asks for up to 15 % more (11 % at d = gamma / 1.6; tests/test_task.py).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.optimize import linprog


def grip_force(blocks: np.ndarray, disturbances: np.ndarray, jaws: Sequence[int] | None = None) -> np.ndarray:
    """The least jaw force (N) that balances each disturbance, ``inf`` where none does.

    blocks : (k, w, 6) the set's contact wrenches, unit normal force, torques over L (mm);
    disturbances : (t, 6) wrenches [f (N); tau (N mm) / L] at the centre of mass;
    jaws : (k,) the jaw (1 or 2) pressing each contact; None: each contact on its own jaw.
    """
    B = np.asarray(blocks, dtype=float)
    D = np.atleast_2d(np.asarray(disturbances, dtype=float))
    k, w = B.shape[:2]
    jaw = np.arange(k) if jaws is None else np.asarray(jaws)
    groups = [np.flatnonzero(jaw == j) for j in np.unique(jaw)]
    n = k * w
    A_eq = np.hstack([B.reshape(n, 6).T, np.zeros((6, 1))])
    A_ub = np.zeros((len(groups), n + 1))
    for r, g in enumerate(groups):
        for i in g:
            A_ub[r, i * w:(i + 1) * w] = 1.0
        A_ub[r, n] = -1.0
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    out = np.full(len(D), np.inf)
    for t, d in enumerate(D):
        scale = float(np.linalg.norm(d))
        if scale == 0.0:
            out[t] = 0.0
            continue
        res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(len(groups)), A_eq=A_eq, b_eq=-d / scale,
                      bounds=[(0, None)] * (n + 1), method="highs")
        if res.status == 0:
            out[t] = float(res.x[n]) * scale
    return out


def weight_and_shake(mass_kg: float, down: np.ndarray, acceleration_m_s2: float = 0.0,
                     axes: np.ndarray | None = None, g: float = 9.81) -> np.ndarray:
    """(t, 6) disturbances: the weight m g along ``down`` and, with an acceleration a, the hand
    accelerating at a along each of ``axes`` (rows, both signs; default: along ``down``), which the
    part feels as -m a on top of its weight."""
    down = np.asarray(down, dtype=float) / np.linalg.norm(down)
    forces = [mass_kg * g * down]
    if acceleration_m_s2 > 0:
        dirs = np.atleast_2d(down if axes is None else np.asarray(axes, dtype=float))
        for e in dirs:
            e = e / np.linalg.norm(e)
            forces += [mass_kg * (g * down - acceleration_m_s2 * s * e) for s in (1.0, -1.0)]
    F = np.array(forces)
    return np.hstack([F, np.zeros_like(F)])


__all__ = ["grip_force", "weight_and_shake"]
