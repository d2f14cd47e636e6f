"""The grip force the verification's own motion needs, by hand physics: the least jaw force
whose contact wrenches balance, at the centre of mass, the part's weight and the inertial
loads of the shake (:func:`..grasp.task.grip_force`, the payload check's linear program).

- linear shake: the hand accelerates at ``shake_g`` along each of its axes, both signs: the part
  feels m (g - a);
- rotary shake: at the peak angular acceleration alpha about each hand axis e, through the flange
  f, the hand has turned by the amplitude (the peaks of a sine coincide), so the part feels its
  weight tilted by that angle, the force -m alpha e x (c - f) and the torque -I alpha e about its
  centre of mass.

Everything in the grasp frame C (z down to the table), lengths in mm.  The stage grips with this
force when it is higher than the template's minimum and the payload check's: the picks then test
whether the hand rule holds in the simulation, not whether the user's setting happens to.
"""

from __future__ import annotations

import numpy as np

from ..grasp import task, wrench
from .shake import AMP_PEAK, PEAK

G = 9.81


def disturbances(inp, s) -> np.ndarray:
    """(t, 6) the wrenches [N; N mm / L] the part feels in the verification's shake."""
    m, c = inp.mass_kg, np.asarray(inp.com_C, dtype=float)
    down = np.array([0.0, 0.0, 1.0])
    out = [m * G * down]
    for e in np.eye(3):
        for sg in (1.0, -1.0):
            out.append(m * (G * down - sg * s.shake_g * G * e))
    theta = np.radians(s.rotary_deg)
    w = 2 * np.pi * s.rotary_hz
    alpha = theta / AMP_PEAK[s.shake_periods] * w * w * PEAK[s.shake_periods]  # rad/s^2
    flange = np.array([0.0, 0.0, -inp.standoff_mm])
    I_mm = np.asarray(inp.inertia_C_kg_m2, dtype=float) * 1e6  # kg mm^2
    rows = [np.r_[f, np.zeros(3)] for f in out]
    for e in np.eye(3):
        for sg in (1.0, -1.0):
            a = sg * alpha
            K = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
            R = np.eye(3) + np.sin(-sg * theta) * K + (1 - np.cos(theta)) * K @ K  # the hand turned back
            f = m * G * (R @ down) - m * a * np.cross(e, c - flange) * 1e-3  # N (mm -> m in the lever)
            tau = -a * (I_mm @ e) * 1e-3  # N mm
            rows.append(np.r_[f, tau / inp.torque_length_mm])
    return np.array(rows)


def shake_force(inp, s) -> float | None:
    """The least jaw force for the whole shake (N), None when the inputs lack the contact normals
    (a folder written before they were recorded)."""
    if inp.normals_C is None or inp.contact_jaws is None:
        return None
    B = wrench.contact_wrenches(inp.contacts_C, -np.asarray(inp.normals_C, float), inp.com_C, inp.contact_model,
                                mu=inp.mu, torque_length=inp.torque_length_mm, cone_edges=inp.cone_edges,
                                torsion_lever=inp.torsion_lever_mm)
    F = task.grip_force(B, disturbances(inp, s), inp.contact_jaws)
    return float(np.max(F))


def grip_force(inp, opts) -> tuple[float, float | None]:
    """The force the stage grips with for resolved ``opts`` (``--grip-force``, else the most of the
    template's minimum, the payload check's force and the shake's, within the template's maximum),
    and the shake's force (None: see :func:`shake_force`)."""
    hand = shake_force(inp, opts.settings)
    force = opts.grip_force_n if opts.grip_force_n is not None else \
        min(max(inp.grip_force_min_n, inp.payload_force_n, hand or 0.0), inp.grip_force_max_n or float("inf"))
    return force, hand


__all__ = ["disturbances", "grip_force", "shake_force"]
