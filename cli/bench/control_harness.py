"""Bench harness for the control verbs and tests: the sim plant + the controller, a tripod sweep, impulses."""

from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hal.types import LEG_NAMES, FloatArray, RobotState
from pedipush.config import DEFAULT_SCENE, PedipushConfig, load_scene
from pedipush.control.contact import ContactEstimate, ResidualContactEstimator
from pedipush.control.learned import LIFT_HEIGHT_M, READY_AFTER_S, STANDING_AFTER_S, lift_cue
from pedipush.control.model_based import LIFTED_PHASES, ModelBasedPedipulator, Phase
from pedipush.control.observation import ObservationBuilder, staircase_terrain
from pedipush.control.pedipulator import JointLimits, Pedipulator
from pedipush.control.policies import make_pedipulator
from pedipush.control.rigid_body import RigidBodyModel

if TYPE_CHECKING:
    from sim_backend.robot import SimRobot
    from sim_backend.scene_builder import BuiltScene
    from sim_backend.world import SimWorld

log = logging.getLogger(__name__)

LIFTED = LIFTED_PHASES
PUSH_HEIGHT_M = 0.07  # foot centre above the tread (shared/REFERENCE.md)
#: A policy without observable phases (learned): the sweep starts READY_AFTER_S after the
#: request and the run ends STANDING_AFTER_S after the release; it must then stand on four feet.
OPAQUE_LIFT_WAIT_S = READY_AFTER_S
OPAQUE_SETTLE_S = STANDING_AFTER_S


@dataclass
class ControlSim:
    """World + SimRobot + policy + contact estimator, stepped at the control rate."""

    cfg: PedipushConfig
    built: BuiltScene
    world: SimWorld
    robot: SimRobot
    rb: RigidBodyModel
    builder: ObservationBuilder
    policy: Pedipulator  # cfg.control.policy
    estimator: ResidualContactEstimator
    dt: float
    tread_x0: float  # odom x where the push tread starts (its riser)
    tread_z: float  # odom z of the push tread
    push_x_m: float = 0.11  # sweep line: this far onto the push tread
    tick_s: list[float] = field(default_factory=list)  # wall clock per control tick
    tick_cpu_s: list[float] = field(default_factory=list)  # this thread's CPU time per tick
    t0: float = 0.0
    latest: ContactEstimate = field(default_factory=lambda: ContactEstimate(0.0, None, False, 0.0, np.zeros(3)))
    norm_log: list[float] | None = None
    _est_s: float = 0.0
    _est_cpu_s: float = 0.0
    swing_leg_hint: str | None = None  # the lifted leg for a policy that does not report it

    @property
    def model_based(self) -> ModelBasedPedipulator | None:
        return self.policy if isinstance(self.policy, ModelBasedPedipulator) else None

    @property
    def swing_leg(self) -> str | None:
        mb = self.model_based
        return mb.swing_leg if mb is not None else self.swing_leg_hint

    @property
    def time_s(self) -> float:
        return float(self.world.time_s) - self.t0

    def attach_estimator(self) -> None:
        """Run the contact estimator on the state stream at contact.rate_hz (before each tick)."""
        self.world.add_controller(self._estimate, self.cfg.control.contact.rate_hz, "contact")

    def _estimate(self, _t: float) -> None:
        st = self.robot.read_state()  # the sim's sensor model: the plant's work, not timed
        c0, u0 = time.perf_counter(), time.thread_time()
        self.estimator.set_leg(self.swing_leg)
        self.latest = self.estimator.update(st)
        self._est_s = time.perf_counter() - c0
        self._est_cpu_s = time.thread_time() - u0
        if self.norm_log is not None:
            self.norm_log.append(self.latest.residual_norm_nm)

    def tick(self, target: FloatArray | None, leg: str | None) -> tuple[RobotState, ContactEstimate]:
        """Advance one control period, then state → (latest) contact estimate → policy → command.

        The tick time recorded adds the estimator update that ran at the same instant; reading
        the state (the sim's sensor model, on a robot a message already received) is not in it."""
        w = self.world
        w.advance_to(w.time_s + self.dt)
        st = self.robot.read_state()
        c0, u0 = time.perf_counter(), time.thread_time()
        est = self.latest
        obs = self.builder.build(st, target, leg)
        cmd = self.policy.act(obs)
        self.robot.send_joint_command(cmd)
        self.tick_s.append(time.perf_counter() - c0 + self._est_s)
        self.tick_cpu_s.append(time.thread_time() - u0 + self._est_cpu_s)
        return st, est

    def true_foot(self, leg: str) -> FloatArray:
        q, _ = self.rb.from_mujoco(*self.robot.true_qpos_qvel())
        return np.asarray(self.rb.foot_positions(q)[LEG_NAMES.index(leg)])

    def true_tilt_deg(self) -> float:
        r = self.robot.true_body_pose()[:3, :3]
        return float(np.degrees(np.arccos(np.clip(r[2, 2], -1.0, 1.0))))

    def trunk_contact(self) -> bool:
        """The trunk (body) geom touches the ground, stairs or an object."""
        m, d = self.world.model, self.world.data
        base = self.world.body_id("body")
        for k in range(d.ncon):
            b1, b2 = m.geom_bodyid[d.contact.geom1[k]], m.geom_bodyid[d.contact.geom2[k]]
            if base in (b1, b2) and m.body_rootid[b2 if b1 == base else b1] != base:
                return True
        return False

    def set_foot_force(self, leg: str, force: FloatArray) -> None:
        """External force (N, world) at ``leg``'s foot centre (xfrc_applied on the lower leg)."""
        m, d = self.world.model, self.world.data
        bid = self.world.body_id(f"{leg}_lleg")
        foot = d.site_xpos[self.world.site_id(f"{leg}_foot_site")]
        d.xfrc_applied[bid, :3] = force
        d.xfrc_applied[bid, 3:] = np.cross(foot - d.xipos[bid], force)
        del m

    def tick_ms(self, cpu: bool = False) -> dict[str, float]:
        arr = np.asarray(self.tick_cpu_s if cpu else self.tick_s) * 1e3
        return {"p50": float(np.percentile(arr, 50)), "p99": float(np.percentile(arr, 99))}


def _stairs_qpos(rb: RigidBodyModel, x: float, y: float, rise: float, body_z: float) -> FloatArray:
    """Robot qpos (19,) with a level body, front feet on tread 1 and hind feet on the ground."""
    from sim_backend.spot_model import FOOT_RADIUS_M, STANDING_JOINTS, standing_qpos_at_height

    joints = STANDING_JOINTS.copy()
    feet_b = rb.foot_positions_body(joints)
    for leg in range(4):
        target = feet_b[leg].copy()
        ground = rise if leg < 2 else 0.0
        target[2] = ground + FOOT_RADIUS_M - body_z
        joints[3 * leg : 3 * leg + 3], err = rb.leg_ik(leg, target, joints)
        if err > 1e-4:
            raise RuntimeError(f"stairs start pose: leg {leg} IK residual {err:.4f} m")
    return standing_qpos_at_height(x, y, 0.0, body_z, joints)


def open_control_sim(
    cfg: PedipushConfig,
    scene_path: Path | None = None,
    start_x: float | None = None,
    keep_objects: bool = False,
    seed: int = 0,
    settle_s: float = 1.0,
    on_stairs: bool = False,
    nominal: bool = False,
    trial: int = 0,
) -> ControlSim:
    """Robot standing in front of the scene's staircase (objects removed unless ``keep_objects``).

    The plant is the scene's randomised one for ``trial`` (``randomize.robot``), or the nominal
    description with ``nominal``; the controller always uses the nominal description.

    ``on_stairs``: front feet on tread 1, hind feet on the ground, body level; the sweep runs on
    tread 1 beside the stance front foot (stance feet on different treads).
    """
    from sim_backend.robot import SimRobot
    from sim_backend.scene_builder import build_scene
    from sim_backend.spot_model import root_adr, standing_body_height
    from sim_backend.world import SimWorld

    scene = load_scene(scene_path or DEFAULT_SCENE)
    ox, oy, _ = scene.staircase.origin
    rise, run = scene.staircase.rise_m, scene.staircase.run_m
    if start_x is None:
        start_x = ox + 0.08 - 0.3 if on_stairs else ox - 0.58
    upd: dict[str, object] = {"robot": scene.robot.model_copy(update={"start": (start_x, oy, 0.0)})}
    if not keep_objects:
        upd["objects"] = []
    if nominal:
        upd["randomize"] = scene.randomize.model_copy(update={"robot": None})
    scene = scene.model_copy(update=upd)
    built = build_scene(scene, trial=trial, timestep_s=cfg.sim.timestep_s)
    rb = RigidBodyModel()
    if on_stairs:
        qadr, _ = root_adr(built.model)
        q = _stairs_qpos(rb, start_x, oy, rise, standing_body_height() + rise / 2)
        built.data.qpos[qadr : qadr + len(q)] = q
    world = SimWorld(built.model, built.data)
    robot = SimRobot(
        world, cfg.sim, 0.0, np.random.default_rng(seed), watchdog_s=cfg.robot.watchdog_s, plant=built.plant
    )
    robot.connect()
    world.advance_to(settle_s)
    robot.enter_joint_control()
    ctl = cfg.control
    tread = 1
    sim = ControlSim(
        cfg=cfg, built=built, world=world, robot=robot, rb=rb,
        builder=ObservationBuilder(ctl.height_scan, staircase_terrain([built.truth.staircase])),
        policy=make_pedipulator(cfg, rb),
        estimator=ResidualContactEstimator(ctl.contact, rb, JointLimits(cfg.robot)),
        dt=1.0 / cfg.runtime.rates_hz.control, tread_x0=float(ox + (tread - 1) * run),
        tread_z=float(tread * rise), t0=float(world.time_s), push_x_m=0.2 if on_stairs else 0.11,
    )  # fmt: skip
    sim.attach_estimator()
    return sim


@dataclass
class SweepResult:
    leg: str
    tracking_rms_m: float
    tracking_max_m: float
    max_tilt_deg: float
    fell: bool
    final_phase: str
    impulses: int
    contact_flags: int  # estimator IN_CONTACT ticks during the free sweep


def sweep_path(
    sim: ControlSim,
    leg: str,
    length_m: float = 0.3,
    speed_m_s: float = 0.15,
    approach_speed_m_s: float = 0.25,
    rest: FloatArray | None = None,
) -> tuple[list[tuple[float, FloatArray]], tuple[float, float]]:
    """(time, target) knots from the lifted rest point over tread 1 and along a lateral sweep.

    ``rest``: the leg's rest foot (default: the model-based policy's). Returns the knots (time
    from SWING start) and the (start, end) time of the sweep itself."""
    i = LEG_NAMES.index(leg)
    mb = sim.model_based
    if rest is None:
        if mb is None:
            raise ValueError("sweep_path needs the rest foot for a policy without one")
        rest = mb.rest[i]
    lift_h = mb.s.lift_height_m if mb is not None else LIFT_HEIGHT_M
    side = -1.0 if leg == "fr" else 1.0  # sweep outward
    z = sim.tread_z + PUSH_HEIGHT_M
    x = sim.tread_x0 + sim.push_x_m
    y0 = rest[1] - side * 0.08
    above = np.array([x, y0, z + 0.06])
    start = np.array([x, y0, z])
    end = start + np.array([0.0, side * length_m, 0.0])
    lifted = rest + np.array([0.0, 0.0, lift_h])
    knots: list[tuple[float, FloatArray]] = [(0.0, lifted)]
    t = 0.0
    for p, v in ((above, approach_speed_m_s), (start, approach_speed_m_s)):
        t += float(np.linalg.norm(p - knots[-1][1])) / v
        knots.append((t, p))
    t += 0.4
    knots.append((t, start))
    t_sweep = (t, t + length_m / speed_m_s)
    knots.append((t_sweep[1], end))
    knots.append((t_sweep[1] + 0.3, end))
    knots.append((t_sweep[1] + 0.7, end + np.array([0.0, 0.0, 0.06])))
    return knots, t_sweep


def interp_knots(knots: list[tuple[float, FloatArray]], t: float) -> FloatArray:
    ts = [k[0] for k in knots]
    if t <= ts[0]:
        return knots[0][1]
    for (t0, p0), (t1, p1) in itertools.pairwise(knots):
        if t <= t1:
            return p0 + (p1 - p0) * ((t - t0) / max(t1 - t0, 1e-9))
    return knots[-1][1]


def run_sweep(
    sim: ControlSim,
    leg: str,
    rng: np.random.Generator | None = None,
    max_force_n: float = 30.0,
    timeout_s: float = 25.0,
) -> SweepResult:
    """Stand → tripod → sweep on tread 1 → stand; random foot impulses when ``rng`` is given.

    The model-based policy's phases pace the run; any other policy gets the same requests on a
    fixed schedule (OPAQUE_LIFT_WAIT_S, OPAQUE_SETTLE_S) and must end on four feet."""
    errs: list[float] = []
    max_tilt, fell, impulses, flags = 0.0, False, 0, 0
    knots: list[tuple[float, FloatArray]] | None = None
    t_swing, t_sweep, released, t_released = 0.0, (0.0, 0.0), False, 0.0
    next_kick = sim.time_s + (rng.uniform(2.0, 4.0) if rng is not None else np.inf)
    kick_end = -1.0
    t_start = sim.time_s
    mb = sim.model_based
    rest = sim.true_foot(leg) if mb is None else None
    target: FloatArray | None = None
    while sim.time_s - t_start < timeout_s:
        if rest is not None and knots is None:  # a phase-less policy: the lift cue until ready
            target = lift_cue(rest, sim.time_s - t_start)
        swinging = mb.phase is Phase.SWING if mb is not None else sim.time_s - t_start >= OPAQUE_LIFT_WAIT_S
        if knots is None and swinging:
            knots, t_sweep = sweep_path(sim, leg, rest=rest)
            t_swing = sim.time_s
        request: str | None = leg
        if knots is not None:
            tau = sim.time_s - t_swing
            target = interp_knots(knots, tau)
            if tau > knots[-1][0] and not released:
                released, t_released = True, sim.time_s
        if released:
            request = None
        sim.swing_leg_hint = leg if knots is not None and not released else None
        _st, est = sim.tick(target, request)
        if knots is not None and t_sweep[0] <= sim.time_s - t_swing <= t_sweep[1]:
            errs.append(float(np.linalg.norm(sim.true_foot(leg) - interp_knots(knots, sim.time_s - t_swing))))
            flags += int(est.in_contact)
        max_tilt = max(max_tilt, sim.true_tilt_deg())
        fell = fell or sim.trunk_contact()
        lifted = mb.phase in LIFTED if mb is not None else knots is not None and not released
        if rng is not None:
            if sim.time_s >= kick_end and kick_end >= 0:
                sim.set_foot_force(leg, np.zeros(3))
                kick_end = -1.0
            if sim.time_s >= next_kick:
                if lifted:
                    sim.set_foot_force(leg, rng.uniform(-max_force_n, max_force_n, 3))
                    kick_end = sim.time_s + 0.2
                    impulses += 1
                next_kick = sim.time_s + rng.uniform(2.0, 4.0)
        if released and (mb.phase is Phase.STAND if mb is not None else sim.time_s - t_released >= OPAQUE_SETTLE_S):
            break
    sim.swing_leg_hint = None
    sim.set_foot_force(leg, np.zeros(3))
    for _ in range(int(0.5 / sim.dt)):  # settle on four legs
        sim.tick(None, None)
        max_tilt = max(max_tilt, sim.true_tilt_deg())
        fell = fell or sim.trunk_contact()
    standing = mb.phase is Phase.STAND if mb is not None else all(sim.robot.foot_contacts())
    fell = fell or sim.true_tilt_deg() >= 10.0 or not standing
    final = mb.phase.value if mb is not None else ("stand" if standing else "not_standing")
    rms = float(np.sqrt(np.mean(np.square(errs)))) if errs else float("nan")
    return SweepResult(leg, rms, max(errs) if errs else float("nan"), max_tilt, fell, final, impulses, flags)
