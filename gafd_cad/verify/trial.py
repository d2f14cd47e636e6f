"""One simulated pick: approach, close, lift, hold, shake; and the break-away ramps.

The hand follows a prescribed path (its six joints' positions and velocities are set every
step, so the contact solver sees the fingers' true velocities); the jaws follow their servos.
The part starts displaced by the trial's pose error in the table plane and turned about the
vertical axis through its centre of mass.
"""

from __future__ import annotations

import time

import numpy as np

from ..kinds import GraspType
from .records import PickSpec, PoseError, TrialResult  # noqa: F401 - the records of a pick, used with it
from .scene import MM, SimSettings
from .shake import AMP_PEAK, PEAK, window

G = 9.81
#: the part moved more than this before the jaws closed: the fingers hit it on the way in
CLASH_MM, CLASH_DEG = 1.0, 2.0
#: a part in a fixture cannot be pushed: the hand reaching this deep into it on the way down clashes
FIXTURE_CLASH_MM = 0.5
#: success: the part stays within these of its pose in the hand from the end of closing to the end
SLIP_MM, SLIP_DEG = 2.0, 3.0
#: lifted: the part rose at least this fraction of the lift
RISE_FRACTION = 0.95
#: dropped: at the end it is this far from its pose in the hand (or back near the table)
DROP_MM = 20.0
#: break-away: the ramp stops at this slip
BREAK_MM, BREAK_DEG = 1.0, 2.0


class Pick:
    """A model of one design, run trial after trial (a fresh state each time)."""

    def __init__(self, model, inp: PickSpec, s: SimSettings, grip_force_n: float):
        import mujoco

        self.mj = mujoco
        mujoco.set_mju_user_warning(lambda msg: None)  # counted in mjData.warning, read after each pick, not printed
        self.m, self.inp, self.s, self.F = model, inp, s, grip_force_n
        self.d = mujoco.MjData(model)
        hand = ("hand_x", "hand_y", "hand_z", "hand_rx", "hand_ry", "hand_rz")
        jid = {n: model.joint(n).id for n in hand + ("jaw1", "jaw2", "part")}
        self.hand_q = np.array([model.jnt_qposadr[jid[n]] for n in hand])
        self.hand_v = np.array([model.jnt_dofadr[jid[n]] for n in hand])
        self.jaw_q = np.array([model.jnt_qposadr[jid["jaw1"]], model.jnt_qposadr[jid["jaw2"]]])
        self.part_q = model.jnt_qposadr[jid["part"]]
        self.arc_q = {}
        for k in (1, 2):
            eq = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"arc{k}")
            if eq >= 0:
                self.arc_q[k] = (model.jnt_qposadr[model.joint(f"jaw{k}_z").id], np.array(model.eq_data[eq][:5]))
        self.part_v = model.jnt_dofadr[jid["part"]]
        #: the fixture's weld (scene.build adds it with --fixture), -1 without one
        self.fixture = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "fixture") if inp.fixture else -1
        self.hold: bool = False  # the fixture holds the part now
        self.halted = False  # the contacts passed the settings' budget: the pick stops stepping
        self.release_t = 0.0
        self.part_b = model.body("part").id
        self.hand_b = model.body("hand").id
        self.part_geoms = set(np.nonzero(model.geom_bodyid == self.part_b)[0])
        self.finger_geoms = set(np.nonzero(np.isin(model.geom_bodyid, [model.body("jaw1").id,
                                                                        model.body("jaw2").id]))[0])
        self.jaw1_geoms = set(np.nonzero(model.geom_bodyid == model.body("jaw1").id)[0])
        self.table_geoms = {model.geom("table").id}
        self.q_a = inp.jaw_approach_mm - inp.jaw_grasp_mm  # the jaws' joints at the approach
        ext = inp.grasp_type != GraspType.INTERNAL
        lo, hi = inp.jaw_range_mm
        # the servo's target runs past the end of the stroke: blocked, the jaw presses with the full force
        self.q_end = (lo if ext else hi) - (1 if ext else -1) * 2 * s.servo_full_force_error_m / MM
        self.lift0 = (inp.approach_lift_mm * MM) + s.approach_clearance_m

    # ------------------------------------------------------------------ the motion
    def _schedule(self):
        """End times (s) of: settling, the approach, the closing, the lift, the hold."""
        s = self.s
        t = [s.settle_s]
        t.append(t[-1] + self.lift0 / s.approach_speed_m_s)
        t.append(t[-1] + abs(self.q_end - self.q_a) * MM / s.jaw_speed_m_s + s.close_settle_s)
        t.append(t[-1] + 2 * s.lift_m / s.lift_speed_m_s)  # a cycloid peaking at the lift speed
        t.append(t[-1] + s.hold_s)
        return t

    def duration(self, sched, shake: bool = True) -> float:
        s = self.s
        return sched[4] + (3 * s.shake_periods / s.shake_hz + 3 * s.shake_periods / s.rotary_hz if shake else 0.0)

    def trajectory(self, sched, t_end: float, shake: bool = True):
        """The hand's joints (n, 6) (x, y, z, rx, ry, rz relative to the grasp pose; m, rad), their
        velocities, and the jaws' servo targets (n,) at every step up to ``t_end``; without
        ``shake`` the hand stays still after the hold (the ramps)."""
        s, dt = self.s, self.m.opt.timestep
        t = np.arange(int(np.ceil(t_end / dt)) + 2) * dt
        q = np.zeros((len(t), 6))
        q[:, 2] = np.where(t < sched[0], self.lift0, np.maximum(0.0, self.lift0 - (t - sched[0]) * s.approach_speed_m_s))
        q[t >= sched[1], 2] = 0.0
        u = np.clip((t - sched[2]) / (sched[3] - sched[2]), 0.0, 1.0)
        q[:, 2] += np.where(t >= sched[2], s.lift_m * (u - np.sin(2 * np.pi * u) / (2 * np.pi)), 0.0)
        shake = t - sched[4] if shake else np.full_like(t, -1.0)
        lin, rot = s.shake_periods / s.shake_hz, s.shake_periods / s.rotary_hz
        for k in range(3):  # linear along x, y, z of the hand, then rotary about them, one after the other
            r = (shake - k * lin) / lin
            on = (r >= 0) & (r < 1)
            q[on, k] += window(r[on], s.shake_periods) * self._linear_amp
            r = (shake - 3 * lin - k * rot) / rot
            on = (r >= 0) & (r < 1)
            q[on, 3 + k] = window(r[on], s.shake_periods) * self._rotary_amp
        v = np.gradient(q, dt, axis=0)
        step = np.clip((t - sched[1]) * s.jaw_speed_m_s / MM, 0.0, abs(self.q_end - self.q_a))
        target = np.where(t < sched[1], self.q_a, self.q_a + np.sign(self.q_end - self.q_a) * step) * MM
        return q, v, target

    @property
    def _linear_amp(self) -> float:
        """Amplitude (m) whose windowed shake peaks at shake_g."""
        w = 2 * np.pi * self.s.shake_hz
        return self.s.shake_g * G / (w * w * PEAK[self.s.shake_periods])

    @property
    def _rotary_amp(self) -> float:
        return np.radians(self.s.rotary_deg) / AMP_PEAK[self.s.shake_periods]

    # ------------------------------------------------------------------ one run
    def put_jaws(self, q: float) -> None:
        """Both jaws at slide ``q`` (m, 0 at the designed contacts), a linkage's on its arc."""
        self.d.qpos[self.jaw_q] = q
        for adr, c in self.arc_q.values():
            self.d.qpos[adr] = np.polyval(c[::-1], q)

    def reset(self, err: PoseError) -> None:
        mj, m, d = self.mj, self.m, self.d
        mj.mj_resetData(m, d)
        self.halted = False
        c = self.inp.com_C
        com = np.array([c[0], -c[1], -c[2]]) * MM
        a = np.radians(err.yaw_deg)
        Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        pos = com - Rz @ com + np.array([err.dx_mm, err.dy_mm, 0.0]) * MM
        d.qpos[self.part_q:self.part_q + 3] = pos
        d.qpos[self.part_q + 3:self.part_q + 7] = [np.cos(a / 2), 0, 0, np.sin(a / 2)]
        self.put_jaws(self.q_a * MM)
        d.ctrl[:] = self.q_a * MM
        d.qpos[self.hand_q] = [0.0, 0.0, self.lift0, 0.0, 0.0, 0.0]
        mj.mj_forward(m, d)
        self.hold = self.fixture >= 0  # mj_resetData left the weld off
        if self.hold:  # welded where it was put until the fingers have closed on it, then let go before the
            # closing's settle, so that the jaws (coupled, as a real gripper's) take an off-centre part
            # from the fixture before the grip is judged
            m.eq_data[self.fixture, 3:6] = d.qpos[self.part_q:self.part_q + 3]
            m.eq_data[self.fixture, 6:10] = d.qpos[self.part_q + 3:self.part_q + 7]
            d.eq_active[self.fixture] = 1
            self.release_t = self._schedule()[2] - self.s.close_settle_s

    def _rel(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.d
        Rh = d.xmat[self.hand_b].reshape(3, 3)
        Rp = d.xmat[self.part_b].reshape(3, 3)
        return Rh.T @ (d.xpos[self.part_b] - d.xpos[self.hand_b]), Rh.T @ Rp

    def squeeze(self) -> float:
        """The force (N) finger 1 presses on the part along the closing axis: the normal forces of
        their contacts (MuJoCo's mj_contactForce), summed in the world frame."""
        mj, m, d = self.mj, self.m, self.d
        f6, total = np.zeros(6), 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if c.exclude or c.efc_address < 0:
                continue
            g1, g2 = c.geom1, c.geom2
            if not ((g1 in self.part_geoms and g2 in self.jaw1_geoms) or (g2 in self.part_geoms and g1 in self.jaw1_geoms)):
                continue
            mj.mj_contactForce(m, d, i, f6)
            total += abs(float((c.frame.reshape(3, 3).T @ f6[:3])[0]))
        return total

    def grip_ramp(self, start_n: float, end_n: float, ramp_s: float = 3.0, slip_mm: float = 0.25,
                  slip_deg: float = 0.5) -> float:
        """The grip force (N) at which the held part starts to slip (``slip_mm`` or ``slip_deg``)
        while the jaws' force limit ramps from ``start_n`` down to ``end_n``; nan when it holds."""
        sched = self._schedule()
        traj = self.trajectory(sched, sched[4] + ramp_s, shake=False)
        self._held_state(sched, traj)
        ref_p, ref_R = self._rel()
        t0, m = self.d.time, self.m
        limits = m.actuator_forcerange.copy()
        state = {"f": start_n}

        def force(t):  # not a push: the jaws' force limit follows the ramp
            state["f"] = start_n + (end_n - start_n) * min(1.0, (t - t0) / ramp_s)
            m.actuator_forcerange[:] = [-state["f"], state["f"]]
            return np.zeros(6)

        def watch():
            p, R = self._rel()
            return np.linalg.norm(p - ref_p) / MM > slip_mm or _angle(ref_R.T @ R) > slip_deg

        try:
            self.step_to(t0 + ramp_s, traj, force=force, watch=watch)
        finally:
            m.actuator_forcerange[:] = limits
        return state["f"] if self.d.time < t0 + ramp_s - 1e-9 else float("nan")

    def _touching(self) -> bool:
        """Both fingers touch the part."""
        d, seen = self.d, set()
        for c in d.contact[:d.ncon]:
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if a in self.part_geoms and b in self.finger_geoms:
                    seen.add(1 if b in self.jaw1_geoms else 2)
        return seen == {1, 2}

    def _hand_contact(self) -> tuple[float, float] | None:
        """The deepest contact (mm) of anything but the table (a finger, a jaw, the housing) with
        the part, and the normal force (N) of those contacts; None when nothing of the hand touches it."""
        d, f6 = self.d, np.zeros(6)
        hit, depth, force = False, 0.0, 0.0
        for i, c in enumerate(d.contact[:d.ncon]):
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if a in self.part_geoms and b not in self.part_geoms and b not in self.table_geoms:
                    hit, depth = True, max(depth, -float(c.dist) / MM)
                    if c.efc_address >= 0:
                        self.mj.mj_contactForce(self.m, d, i, f6)
                        force += abs(float(f6[0]))
        return (depth, force) if hit else None

    def _penetration(self) -> float:
        d, worst = self.d, 0.0
        for c in d.contact[:d.ncon]:
            g1, g2 = c.geom1, c.geom2
            if (g1 in self.part_geoms and g2 in self.finger_geoms) or (g2 in self.part_geoms and g1 in self.finger_geoms):
                worst = max(worst, -float(c.dist))
        return worst / MM

    def step_to(self, t_end: float, traj, force=None, watch=None) -> float:
        """Advance to ``t_end`` along ``traj`` (:meth:`trajectory`); ``force(t) -> (6,)`` pushes
        the part (world force and torque); ``watch()`` returning True stops early."""
        m, d, mj = self.m, self.d, self.mj
        q, v, target = traj
        dt = m.opt.timestep
        budget = self.s.contact_budget
        while d.time < t_end - 1e-12 and not self.halted:
            i = int(round(d.time / dt))
            d.qpos[self.hand_q] = q[i]
            d.qvel[self.hand_v] = v[i]
            d.ctrl[:] = target[i]
            if force is not None:
                d.xfrc_applied[self.part_b] = force(d.time)
            if self.hold and d.time >= self.release_t:
                d.eq_active[self.fixture], self.hold = 0, False
            mj.mj_step(m, d)
            self.halted = budget is not None and d.ncon > budget  # a pick this heavy runs on the tips as cells
            if self.halted or (watch is not None and i % 4 == 0 and watch()):
                break
        return d.time

    def run(self, index: int, err: PoseError, shake: bool = True) -> TrialResult:
        t0 = time.perf_counter()
        self.reset(err)
        sched = self._schedule()
        traj = self._traj(sched, shake)
        d = self.d
        start_p, start_R = d.xpos[self.part_b].copy(), d.xmat[self.part_b].reshape(3, 3).copy()
        first: list = []  # the part's pose when the hand first touched it

        pushed = [0.0, 0.0]  # in a fixture: the hand's deepest reach into the part on the way down, its push

        def touched():
            hit = self._hand_contact()
            if not first and hit is not None:
                first.append((d.xpos[self.part_b].copy(), d.xmat[self.part_b].reshape(3, 3).copy()))
            if self.hold and hit is not None:
                pushed[:] = max(pushed[0], hit[0]), max(pushed[1], hit[1])
            return False

        self.step_to(sched[0], traj, watch=touched)
        settled_p = d.xpos[self.part_b].copy()
        settled_R = d.xmat[self.part_b].reshape(3, 3).copy()
        self.step_to(sched[1], traj, watch=touched)
        moved = np.linalg.norm(d.xpos[self.part_b] - settled_p) / MM
        turned = _angle(settled_R.T @ d.xmat[self.part_b].reshape(3, 3))
        alone_p, alone_R = first[0] if first else (d.xpos[self.part_b], d.xmat[self.part_b].reshape(3, 3))
        alone_mm = float(np.linalg.norm(alone_p - start_p)) / MM
        alone_deg = _angle(start_R.T @ alone_R)
        unstable = alone_mm > CLASH_MM or alone_deg > CLASH_DEG  # it did not stay where it was put
        # in a fixture the part cannot be pushed aside: the hand reaching into it, or pressing on it harder
        # than its weight (which would have shoved a free part), is the clash
        clash = not unstable and (moved > CLASH_MM or turned > CLASH_DEG or pushed[0] > FIXTURE_CLASH_MM
                                  or pushed[1] > self.m.body_mass[self.part_b] * 9.81)
        self.step_to(sched[2], traj)
        # short of the contacts: still open (external), or not yet open enough (internal)
        shortfall = (1.0 if self.inp.grasp_type != GraspType.INTERNAL else -1.0) * float(np.mean(d.qpos[self.jaw_q])) / MM
        ref_p, ref_R = self._rel()
        gripped = self._touching()
        worst = [0.0, 0.0]

        def watch():
            p, R = self._rel()
            worst[0] = max(worst[0], float(np.linalg.norm(p - ref_p)) / MM)
            worst[1] = max(worst[1], _angle(ref_R.T @ R))
            return worst[0] > 3 * DROP_MM

        self.step_to(sched[3], traj, watch=watch)
        forces, pen = [], 0.0
        while d.time < sched[4] - 1e-12 and worst[0] <= 3 * DROP_MM and not self.halted:
            self.step_to(min(sched[4], d.time + 0.01), traj, watch=watch)
            forces.append(self.squeeze())
            pen = max(pen, self._penetration())
        rise = (d.xpos[self.part_b][2] - settled_p[2]) / MM
        if shake:
            self.step_to(self.duration(sched), traj, watch=watch)
        end_p, _ = self._rel()
        dropped = float(np.linalg.norm(end_p - ref_p)) / MM > DROP_MM or d.xpos[self.part_b][2] - settled_p[2] < 0.5 * self.s.lift_m
        if unstable:
            outcome = "unstable"
        elif clash:
            outcome = "clash"
        elif not gripped:  # the fingers closed on nothing (or on the part's side only one of them)
            outcome = "not_lifted"
        elif dropped or rise < RISE_FRACTION * self.s.lift_m / MM:  # gripped, then lost on the way up
            outcome = "dropped"
        elif worst[0] > SLIP_MM or worst[1] > SLIP_DEG:  # held, but moved in the hand
            outcome = "slipped"
        else:
            outcome = "success"
        f = np.array(forces) if forces else np.zeros(1)
        return TrialResult(index, err, outcome, float(rise), worst[0], worst[1], float(f.mean()),
                           float((f.max() - f.min()) / max(f.mean(), 1e-9)), shortfall, pen, time.perf_counter() - t0,
                           alone_mm, float(alone_deg), self.overflow())

    def overflow(self) -> int:
        """The steps whose contacts overflowed MuJoCo's arena, and one more when the contacts passed
        the settings' budget and stopped the pick (what follows was not simulated)."""
        w = self.mj.mjtWarning
        return int(sum(self.d.warning[int(k)].number for k in (w.mjWARN_CNSTRFULL, w.mjWARN_CONTACTFULL))) + self.halted

    def breakaway(self, direction: np.ndarray, torque: bool, cap: float, ramp_s: float = 1.5) -> tuple[float, int]:
        """The force (N) or torque (N m) along ``direction`` (world) at which the held part slips
        1 mm or 2 deg, ramped from zero to ``cap`` (``inf`` when it holds at the cap), and the
        steps whose contacts overflowed MuJoCo's arena, in the pick up to the hold and in the ramp."""
        sched = self._schedule()
        traj = self.trajectory(sched, sched[4] + ramp_s, shake=False)
        self._held_state(sched, traj)
        full = self.overflow()  # the ramp's own: the counts run on (mj_setState keeps them)
        ref_p, ref_R = self._rel()
        t_start = self.d.time
        u = np.asarray(direction, float) / np.linalg.norm(direction)

        def force(t):
            f = np.zeros(6)
            f[3 if torque else 0:6 if torque else 3] = u * cap * min(1.0, (t - t_start) / ramp_s)
            return f

        def watch():
            p, R = self._rel()
            return np.linalg.norm(p - ref_p) / MM > BREAK_MM or _angle(ref_R.T @ R) > BREAK_DEG

        self.step_to(t_start + ramp_s, traj, force=force, watch=watch)
        t = self.d.time - t_start
        return (float(cap * t / ramp_s) if t < ramp_s - 1e-9 else float("inf")), self._held_full + self.overflow() - full

    def _held_state(self, sched, traj) -> None:
        """The nominal pick at the end of the hold: simulated once, then restored for every ramp."""
        mj, m, d = self.mj, self.m, self.d
        spec = mj.mjtState.mjSTATE_INTEGRATION
        if getattr(self, "_held", None) is None:
            self.reset(PoseError(0.0, 0.0, 0.0))
            self.step_to(sched[4], traj)
            # a hold reached on dropped contacts (or stopped at the budget) makes every ramp's figure suspect
            self._held_full, self._held_halted = self.overflow(), self.halted
            self._held = np.empty(mj.mj_stateSize(m, spec))
            mj.mj_getState(m, d, self._held, spec)
        else:
            mj.mj_setState(m, d, self._held, spec)
            mj.mj_forward(m, d)
            self.halted = self._held_halted

    def _traj(self, sched, shake: bool):
        key = (tuple(sched), shake)
        if getattr(self, "_cache", (None,))[0] != key:
            self._cache = (key, self.trajectory(sched, self.duration(sched, shake), shake))
        return self._cache[1]


def _angle(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))
