"""``--tip-style vee``: on a contact of a cylinder whose axis runs along the approach, or of a sphere,
the fingertip gets a V-groove along the approach instead of the imprint, so a part that arrives up
to ``--position-error`` off across the closing axis is pushed back to the designed contact.

Geometry in the tip's plane (x along the closing axis, y across it): the part's section is a
circle of radius r about its centre o (the sphere's, or the shaft axis's at the contact's height),
on the inner side of the designed contact c (beta is the tip's outward side).  The groove's two
flanks are tangent to that circle, symmetric about the closing axis through o, each at the half
angle alpha to it; the apex lies at o + beta r / sin(alpha), the tangent points at
o + r (beta sin(alpha), +-cos(alpha)), so the grip's line passes through the centre.  A part displaced by delta along y meets one flank first;
it slides towards the apex when the flank's normal leans from the closing axis by more than the
friction angle: 90 deg - alpha > atan(mu) (a V-block's self-centring rule), with a 5 deg margin.
The flanks must lie inside the tip block: the tangent points within its width (less the lead-in
chamfer) and its depth into the part side; a V deeper than the tip gets a flat bottom 1.5 mm
before the tip's back (the part touches the flanks only).
The flanks stand ``VEE_GAP_MM`` (or the clearance) off the part at the nominal pose, so no boolean
meets a tangent contact.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

ALPHA_MIN_DEG = 45.0  #: a 90 deg V-block where the tip allows it
MARGIN_DEG = 5.0  #: below the friction-angle limit
WALL_MM = 1.5  #: tip material kept behind the apex
EDGE_MM = 0.5  #: tangent points kept this far inside the tip's width and depth
VEE_GAP_MM = 0.02
AXIS_TOL_DEG = 10.0  #: a cylinder's axis this close to the approach


def round_contacts(grasp, arr, pose) -> list[tuple[str, float, np.ndarray] | None]:
    """(kind, radius, centre) of each contact's face where a vee can hold it, the centre being the
    sphere's or the cylinder axis's point at the contact's height, in C: a convex sphere, or a
    convex cylinder (a shaft, not a bore) whose axis lies within AXIS_TOL_DEG of the approach
    (z of C); None elsewhere."""
    from ..occ import topo

    out = []
    for fid, p, n in zip(grasp.face_ids, grasp.points, grasp.normals):
        rs = topo.round_surface(arr.part.faces[fid - 1]) if 0 < fid <= len(arr.part.faces) else None
        if rs is None:
            out.append(None)
            continue
        kind, r, axis_W, centre = rs
        if kind == "cylinder":
            centre = centre + ((p - centre) @ axis_W) * axis_W
        convex = float((p - centre) @ n) > 0  # the outward normal points away from the axis: material inside
        along = abs(float((pose.R.T @ axis_W)[2]))
        ok = convex and (kind == "sphere" or along >= np.cos(np.radians(AXIS_TOL_DEG)))
        out.append((kind, r, pose.to_C(centre[None])[0]) if ok else None)
    return out


def target_deg(mu: float) -> float:
    """The half angle a vee is laid out for: 5 deg inside the self-centring limit, 45 at least."""
    return max(ALPHA_MIN_DEG, 90.0 - np.degrees(np.arctan(mu)) - 2 * MARGIN_DEG)


def _offsets(contact, beta: float, centre) -> tuple[float, float]:
    """The round's centre from the contact: e_x inwards along the closing axis, e_y across it."""
    c, o = np.asarray(contact, dtype=float), np.asarray(centre, dtype=float)
    return float(beta * (c[0] - o[0])), float(o[1] - c[1])


def tip_options(opts, rounds: list, contacts_C: np.ndarray, betas: np.ndarray, mu: float,
                base: tuple[float, float, float]):
    """The design options with tips wide and deep enough for the groove of every round contact at
    :func:`target_deg` (the layout may still narrow them for the stroke; then :func:`apply` keeps
    the imprint and says why)."""
    a = np.radians(target_deg(mu))
    w0, _, d0 = base
    width, depth = opts.tip_width_mm or w0, opts.tip_depth_mm or d0
    for rnd, c, b in zip(rounds, contacts_C, betas):
        if rnd is None:
            continue
        _, r, o = rnd
        e_x, e_y = _offsets(c, b, o)
        width = max(width, 2.0 * (abs(e_y) + r * np.cos(a) + opts.position_error_mm + EDGE_MM) + 0.2)
        depth = max(depth, e_x - r * np.sin(a) + EDGE_MM + 0.2)
    return replace(opts, tip_width_mm=float(width), tip_depth_mm=float(depth))


def half_angle(r: float, tip, mu: float, centre=None) -> tuple[float | None, str]:
    """The groove's half angle (deg) for a round of radius ``r`` about ``centre`` (x, y in C; by
    default on the closing axis through the contact, r inside it) in ``tip``, or None and why not."""
    o = np.asarray(centre if centre is not None else [tip.contact[0] - tip.beta * r, tip.contact[1]], dtype=float)
    e_x, e_y = _offsets(tip.contact, tip.beta, o)
    a_max = 90.0 - np.degrees(np.arctan(mu)) - MARGIN_DEG
    half_w = tip.width / 2 - max(tip.chamfer, 0.0) - EDGE_MM - abs(e_y)
    if half_w <= 0:
        return None, f"the tip ({tip.width:.1f} mm wide) leaves no room for a groove"
    a_w = np.degrees(np.arccos(min(1.0, half_w / r)))  # |e_y| + r cos(a) within the half width
    a_d = np.degrees(np.arcsin(np.clip((e_x - tip.depth_in + EDGE_MM) / r, 0.0, 1.0)))  # tangent inside the depth
    a = max(ALPHA_MIN_DEG, a_w, a_d)
    if a > a_max:
        lim = "width" if a_w >= a_d else "depth"
        return None, (f"a groove for its {r:.1f} mm radius within the tip's {lim} needs a half angle of {a:.0f} deg, "
                      f"above the {a_max:.0f} deg at which mu {mu:g} still lets the part slide to the apex")
    if tip.back - WALL_MM < r - e_x + EDGE_MM:
        return None, f"the tip reaches only {tip.back:.1f} mm behind the contact: no room for the groove's bottom"
    return float(a), ""


def apply(lay, rounds: list, contacts_C: np.ndarray, mu: float):
    """The layout with a groove on each tip whose contact is round (``rounds`` per contact, from
    :func:`round_contacts`), and a note for every tip that keeps its imprint and why."""
    notes = []
    fingers = []
    for f in lay.fingers:
        tips = []
        for k, tip in enumerate(f.tips):
            i = int(np.argmin(np.linalg.norm(contacts_C - np.asarray(tip.contact), axis=1)))
            rnd = rounds[i]
            if rnd is None:
                notes.append(f"{f.name} tip {k + 1}: imprint kept, its contact is not on a ball or on a shaft along "
                             f"the approach")
                tips.append(tip)
                continue
            a, why = half_angle(rnd[1], tip, mu, rnd[2][:2])
            if a is None:
                notes.append(f"{f.name} tip {k + 1}: imprint kept: {why}")
                tips.append(tip)
                continue
            tips.append(replace(tip, vee_deg=a, vee_radius=rnd[1], vee_gap=max(tip.clearance, VEE_GAP_MM),
                                vee_centre=[float(rnd[2][0]), float(rnd[2][1])]))
        fingers.append(replace(f, tips=tips))
    return replace(lay, fingers=tuple(fingers)), tuple(notes)


def groove(tip) -> np.ndarray:
    """The groove's cross-section in the tip's plane, (n, 2) points (x, y): the V symmetric about
    the closing axis through the round's centre, from its apex opening towards the part, long
    enough to leave the block; where the apex lies deeper than the tip leaves room for (WALL_MM
    before its back) the V has a flat bottom there, which the part never reaches (it touches the
    flanks only).  The block minus its prism along z is the grooved tip."""
    c = np.asarray(tip.contact, dtype=float)
    o = np.asarray(tip.vee_centre if tip.vee_centre is not None else [c[0] - tip.beta * tip.vee_radius, c[1]])
    a = np.radians(tip.vee_deg)
    b = tip.beta
    apex = (tip.vee_radius + tip.vee_gap) / np.sin(a)  # from the centre, outwards
    reach = tip.back + tip.depth_in + 2 * tip.vee_radius + 5.0
    x_far, spread = o[0] + b * (apex - reach), reach * np.tan(a)
    bottom = b * (c[0] + b * (tip.back - WALL_MM) - o[0])  # from the centre, outwards
    if apex <= bottom:
        return np.array([[o[0] + b * apex, o[1]], [x_far, o[1] + spread], [x_far, o[1] - spread]])
    half = (apex - bottom) * np.tan(a)
    x_b = o[0] + b * bottom
    return np.array([[x_b, o[1] + half], [x_far, o[1] + spread], [x_far, o[1] - spread], [x_b, o[1] - half]])
