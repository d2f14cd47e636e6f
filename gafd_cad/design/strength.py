"""Finger strength: a beam check of each finger's body (Euler-Bernoulli, as RobWork gripperz's
finger stress index).

The body is a swept section, thickness t in the x-z plane of C and width w across it, along a
planar polyline from the mounting plate (its root) to the fingertip.  The part loads the tip at
the finger's contacts with the grip force F along the closing axis and with its share of the
payload, m (g + a) / 2, along the approach.  The bending moment about the across axis at a point
p of the path is at most F |dz| + W |dx| (dx, dz from p to the contacts' centroid); it is linear
along each straight run, so its largest value is at a vertex, and the stress there is
6 M / (w t^2).  The tip's deflection along the closing axis under F is the unit-load integral
F / (E I) * int dz(s)^2 ds over the path (I = w t^3 / 12).  The moment on the jaw is the same
sum taken at the mounting face's centre.

The grip force checked is the design's: the larger of the gripper's least force and the force
the payload check asks for.  The figure a user can set the gripper to is reported too: the
force at which the stress reaches the material's allowable.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..arrange.materials import Strength
from .finger import FingerParams

G = 9.81
#: a tip deflection above this (mm) under the grip force is reported as a warning
DEFLECTION_WARN_MM = 0.5
#: samples per straight run of the body's path for the deflection integral
_SAMPLES = 64


@dataclass(frozen=True)
class FingerStrength:
    name: str
    length_mm: float  # along the body's path, plate to tip
    section_mm: tuple[float, float]  # thickness, width
    moment_nm: float  # largest bending moment in the body
    at: str  # where it acts
    stress_mpa: float
    allowable_mpa: float
    deflection_mm: float  # the tip along the closing axis under the grip force
    jaw_moment_nm: float  # on the jaw, at its mounting face's centre
    max_grip_force_n: float  # the grip force at which the stress reaches the allowable (weight included)

    @property
    def ok(self) -> bool:
        return self.stress_mpa <= self.allowable_mpa


@dataclass(frozen=True)
class StrengthCheck:
    material: str  # the finger material
    checked_as: str  # the body's material (a coating's backing)
    allowable_mpa: float
    modulus_mpa: float
    source: str
    grip_force_n: float
    payload_share_n: float  # m (g + a) / 2 on each finger
    fingers: tuple[FingerStrength, ...]
    thickened_from_mm: float | None = None  # the section's thickness before the check thickened it

    @property
    def ok(self) -> bool:
        return all(f.ok for f in self.fingers)

    @property
    def max_grip_force_n(self) -> float:
        return min(f.max_grip_force_n for f in self.fingers)

    def reason(self) -> str:
        """Why the fingers are too weak, in one clause ('' when they are not)."""
        bad = [f for f in self.fingers if not f.ok]
        if not bad:
            return ""
        f = max(bad, key=lambda b: b.stress_mpa / b.allowable_mpa)
        t, w = f.section_mm
        return (f"{f.name} is overstressed: {f.stress_mpa:.0f} MPa of bending {f.at} under {self.grip_force_n:.0f} N "
                f"of grip force, more than the {f.allowable_mpa:g} MPa {self.checked_as} allows (section {t:g} x {w:g} mm, "
                f"which holds {f.max_grip_force_n:.1f} N)")

    def notes(self) -> tuple[str, ...]:
        out = []
        if self.thickened_from_mm is not None:
            out.append(f"finger body thickened from {self.thickened_from_mm:g} to {self.fingers[0].section_mm[0]:g} mm "
                       f"to carry {self.grip_force_n:.0f} N of grip force within {self.allowable_mpa:g} MPa")
        for f in self.fingers:
            if f.deflection_mm > DEFLECTION_WARN_MM:
                out.append(f"{f.name}'s tip deflects {f.deflection_mm:.2f} mm under {self.grip_force_n:.0f} N of grip "
                           f"force ({self.checked_as}, E {self.modulus_mpa:g} MPa)")
        return tuple(out)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ok"] = self.ok
        d["max_grip_force_n"] = self.max_grip_force_n
        d["fingers"] = [dict(asdict(f), ok=f.ok) for f in self.fingers]
        d["rule"] = ("Euler beam from the plate to the tip: stress 6 M / (w t^2) with M <= F |dz| + W |dx|; "
                     "deflection F / (E I) int dz^2 ds")
        return d


def design_force(gripper, payload, internal: bool) -> float:
    """The grip force the design works at: the gripper's least force, or what the payload asks."""
    top = gripper.grip_force_opening_max_n if internal else gripper.grip_force_max_n
    need = payload.required_force_n if payload is not None and np.isfinite(payload.required_force_n) else 0.0
    return float(min(top, max(gripper.grip_force_min_n, need)))


def _path_points(f: FingerParams) -> np.ndarray:
    pts = np.asarray(f.body.path, dtype=float) if f.body is not None else np.zeros((0, 2))
    return pts


def finger_strength(f: FingerParams, mat: Strength, force_n: float, share_n: float, face_xz) -> FingerStrength:
    """The beam check of one finger; ``face_xz``: the jaw's mounting-face centre [x, z] in C."""
    C = np.array([[t.contact[0], t.contact[2]] for t in f.tips], dtype=float).mean(axis=0)
    P = _path_points(f)
    if f.body is None or len(P) < 2:
        t, w = (0.0, 0.0)
        return FingerStrength(f.name, 0.0, (t, w), 0.0, "nowhere (no body)", 0.0, mat.allowable_mpa, 0.0,
                              _jaw_moment(C, face_xz, force_n, share_n), float("inf"))
    t, w = float(f.body.thickness), float(f.body.width)
    Z = w * t * t / 6.0  # mm^3
    I = w * t ** 3 / 12.0  # mm^4
    dz, dx = np.abs(C[1] - P[:, 1]), np.abs(C[0] - P[:, 0])
    M = force_n * dz + share_n * dx  # N mm
    i = int(np.argmax(M))
    at = "at the plate" if i == 0 else f"at the body's bend {i} ({P[i, 0]:.1f}, {P[i, 1]:.1f} mm)"
    stress = float(M[i] / Z)
    # unit-load integral along the path: F / (E I) int (z_c - z)^2 ds
    integral, length = 0.0, 0.0
    for a, b in zip(P[:-1], P[1:]):
        seg = float(np.linalg.norm(b - a))
        u = (np.arange(_SAMPLES) + 0.5) / _SAMPLES
        z = a[1] + (b[1] - a[1]) * u
        integral += float(np.sum((C[1] - z) ** 2)) * seg / _SAMPLES
        length += seg
    deflection = force_n * integral / (mat.modulus_mpa * I)
    # the grip force at which the stress reaches the allowable, the weight's share held
    per_n = dz[i] if dz[i] > 1e-9 else 0.0
    room = mat.allowable_mpa * Z - share_n * dx[i]
    fmax = float("inf") if per_n <= 0 else max(0.0, room / per_n)
    return FingerStrength(f.name, round(length, 3), (t, w), round(float(M[i]) / 1000.0, 5), at, round(stress, 3),
                          mat.allowable_mpa, round(deflection, 4), _jaw_moment(C, face_xz, force_n, share_n),
                          round(fmax, 2))


def _jaw_moment(C, face_xz, force_n: float, share_n: float) -> float:
    return round((force_n * abs(C[1] - face_xz[1]) + share_n * abs(C[0] - face_xz[0])) / 1000.0, 5)


def check(fingers, mat: Strength, material: str, force_n: float, mass_kg: float, acceleration_m_s2: float,
          thickened_from_mm: float | None = None) -> StrengthCheck:
    """The beam check of a layout's fingers (``fingers``: FingerParams with their mounting frames in C)."""
    share = mass_kg * (G + acceleration_m_s2) / 2.0
    out = []
    for f in fingers:
        frame = np.asarray(f.mount_frame_C, dtype=float)
        out.append(finger_strength(f, mat, force_n, share, (frame[0, 3], frame[2, 3])))
    return StrengthCheck(material, mat.material, mat.allowable_mpa, mat.modulus_mpa, mat.source, round(force_n, 3),
                         round(share, 5), tuple(out), thickened_from_mm)


def thickness_needed(sc: StrengthCheck) -> float:
    """The least body thickness (mm, rounded up to 0.5) that brings every finger within the allowable
    at its present moments (the moments barely change with the thickness)."""
    need = 0.0
    for f in sc.fingers:
        t, w = f.section_mm
        if w <= 0:
            continue
        need = max(need, float(np.sqrt(6.0 * f.moment_nm * 1000.0 / (w * f.allowable_mpa))))
    return float(np.ceil(need * 1.05 * 2.0) / 2.0)
