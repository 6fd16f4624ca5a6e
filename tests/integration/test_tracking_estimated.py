"""The paper's claim on the robot's own estimates: proprioceptive prediction beats open loop.

The real loop (``pedipush.eval.runner.Trial`` → ``PushSession``) pushes the default scene's box
on the randomised plant (``randomize.robot``: masses, payload, motor strength, joint damping and
friction, command latency, foot friction; the controller keeps the nominal model). It runs twice,
``tracking.predictor=proprioceptive`` and ``=open_loop``, same trial, same seed.

What the tracker is fed is what the robot estimates, nothing from the sim's truth:

- ``pedipush/runtime/control_task.py`` ``ControlTask.tick``: the contact flag is
  ``ResidualContactEstimator.update(state).in_contact`` (``pedipush/control/contact.py``, the
  residual of the measured joint torques against the nominal pinocchio model), and the foot
  position is forward kinematics of the *measured* joints on the nominal model
  (``ControlTask._tripod_estimate``: ``RigidBodyModel.foot_positions``, ``pedipush/control/rigid_body.py``, built from
  ``hal/robot_description.py``) placed with the body pose of ``RobotState.body`` — the robot's own
  odometry and IMU estimate (``sim_backend/robot.py`` ``SimRobot._estimated_body``: drift, bias,
  noise). Both go out as ``ControlFeedback``.
- ``pedipush/planning/executor.py`` ``TaskPlanExecutor._on_push`` calls
  ``Tracker.contact(oid, fb.foot_position)`` only when ``fb.in_contact``; ``begin_push`` /
  ``end_push`` come from the executor's phases.
- ``tests/unit/sim_backend/test_sim_truth_boundary.py`` shows that nothing under pedipush/, hal/
  or drivers/ imports MuJoCo or the sim; :func:`test_tracker_inputs_are_robot_side_estimates`
  below pins the two lines above.

Only this test's judge reads truth (``Trial.judge``, ``SimHandle``): the true box pose at the
push's end, and — as a diagnostic — how far the FK foot fed to the tracker is from the true foot
and whether MuJoCo had the foot on the box when the estimator said contact.

The run is cut once the first push has been judged at its next visual update (the OBSERVE phase
ends; the hook raises, the session safe-stops the robot and logs "run aborted"): the push and its
re-detection are what the claim is about; the rest of the trial (later segments, the climb) is
``tests/integration/test_dry_run.py``'s. About 35-40 s of wall time per run on a loaded 2-core box.

Both predictors run the identical push: until ``end_push`` the executor's commands do not depend
on the predictor (the foot path and its lead bound use the FK foot, not the box), and lockstep is
deterministic for a seed, so the true box ends the first push in the same place in both runs (the
test checks that to 1 mm). The comparison is therefore paired.
"""

from __future__ import annotations

import ast
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from pedipush.eval.outcome import object_outcome, to_world
from pedipush.eval.runner import Trial, TrialSpec
from pedipush.planning.executor_types import Phase, Transition
from pedipush.world.model import WorldModel
from pedipush.world.objects import ObjectStatus
from sim_backend import names

ROOT = Path(__file__).resolve().parents[2]
TRIAL = 0  # the default scene's trial 0 (seed 1); its plant is a randomised draw (asserted below)
#: margin by which the open-loop box must be farther from the true box than the proprioceptive one
#: at the push's end. Measured on trials 0-3 of the default scene (four randomised plants, this
#: harness): proprioceptive 0.022 / 0.023 / 0.022 / 0.009 m, open loop 0.106 / 0.116 / 0.127 /
#: 0.127 m, gaps 0.084-0.118 m. The first segment moves the box about 0.30 m of its 0.43 m primitive
#: (the foot's reach); the open loop puts it at the primitive's end. 5 cm is 60 % of the smallest
#: measured gap and more than twice the largest proprioceptive error.
MARGIN_M = 0.05
#: the proprioceptive prediction at the push's end and at the next visual update (the paper's
#: 0.09 ± 0.04 m for the box on hardware; measured here 0.9-2.3 cm at the push's end and 0.6-2.4 cm
#: at the visual update, trials 0-3)
PROPRIOCEPTIVE_MAX_M = 0.05


class _FirstPushJudged(Exception):
    """Raised from the transition hook to end the run once the first push has been judged."""


@dataclass
class PushRun:
    """One trial cut after its first push's visual update; judged on ground truth."""

    predictor: str
    object_id: int | None = None
    predicted_world: np.ndarray | None = None  # at the push's end (retreat → stand down)
    true_world: np.ndarray | None = None
    end_error_m: float = math.nan
    visual_error_m: float | None = None  # predicted vs the next visual update (the executor's record)
    observe_outcome: str = ""  # how OBSERVE ended (visual update, off the staircase, lost, ...)
    identity_kept: bool = False
    status: ObjectStatus | None = None
    contact_calls: int = 0
    foot_fk_errors_m: list[float] = field(default_factory=list)  # fed foot vs true foot site
    contact_on_box: int = 0  # contact calls when MuJoCo had that foot touching the box
    plant: dict[str, object] = field(default_factory=dict)  # the randomised plant's draw
    nominal_plant: bool = True
    sim_s: float = 0.0
    wall_s: float = 0.0


def _push_once(predictor: str, trial_index: int = TRIAL) -> PushRun:
    spec = TrialSpec(None, trial=trial_index, overrides=(f"tracking.predictor={predictor}",), record=False)
    run = PushRun(predictor)
    wall0 = time.perf_counter()
    with Trial(spec) as trial:
        session, judge = trial.session, trial.judge
        assert session is not None and judge is not None
        handle = trial.backend.handle
        model, data = handle.world.model, handle.world.data
        run.plant, run.nominal_plant = handle.built.plant.summary(), handle.built.plant.nominal
        tracker, executor = session.tracker, session.executor
        obj_body = model.body(names.object_body(0)).id
        obj_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] == obj_body}
        fed_contact = tracker.contact

        def contact(object_id: int, foot_position: npt.ArrayLike) -> None:
            """Judge-side diagnostic around the tracker's input (the input itself is unchanged)."""
            seg = executor.segment
            assert seg is not None
            leg = seg.leg
            true_foot = data.site_xpos[model.site(f"{leg}_foot_site").id]
            true_odom = handle.robot.odom_T_world() @ np.append(true_foot, 1.0)
            run.foot_fk_errors_m.append(float(np.linalg.norm(np.asarray(foot_position) - true_odom[:3])))
            foot_geom = model.geom(f"{leg}_foot").id
            pairs = {(int(c.geom1), int(c.geom2)) for c in data.contact[: data.ncon]}
            run.contact_on_box += any(foot_geom in p and set(p) & obj_geoms for p in pairs)
            run.contact_calls += 1
            fed_contact(object_id, foot_position)

        tracker.contact = contact  # type: ignore[method-assign]
        judged = session.opts.on_transition
        assert judged is not None

        def on_transition(tr: Transition, world: WorldModel) -> None:
            judged(tr, world)  # the trial's own judge (ground-truth error at each push's end)
            oid = tr.object_id
            if tr.source is Phase.RETREAT and tr.target is Phase.STAND_DOWN and run.object_id is None:
                assert oid is not None
                run.object_id = oid
                obj = world.get(oid)
                odom_T_world = judge.truth.odom_T_world()
                run.predicted_world = to_world(odom_T_world, (obj.predicted_box or obj.box).center)
                (true,) = judge.truth.true_objects()
                run.true_world = np.array(true.box.center)
                run.end_error_m = judge.ground_truth_errors_m[oid][0]
            elif tr.source is Phase.OBSERVE and tr.target is not Phase.REOBSERVE and run.object_id is not None:
                oid = run.object_id
                errs = executor.records[-1].prediction_errors_m  # the summary's prediction_errors_m
                run.visual_error_m = errs[0] if errs else None
                run.observe_outcome = tr.reason
                (true,) = judge.truth.true_objects()
                row = object_outcome(
                    true,
                    judge.truth.true_staircase(),
                    world,
                    judge.matcher.ids.get(true.index),
                    judge.truth.odom_T_world(),
                    judge.tol,
                )
                run.identity_kept = bool(row["identity_kept"]) and row["tracked_id"] == oid
                run.status = world.get(oid).status if oid in world else None
                raise _FirstPushJudged

        session.opts.on_transition = on_transition
        with pytest.raises(_FirstPushJudged):
            trial.run()
        run.sim_s = trial.backend.clock.now_s()
    run.wall_s = time.perf_counter() - wall0
    return run


def _line(r: PushRun) -> str:
    fk = np.asarray(r.foot_fk_errors_m)
    return (
        f"  {r.predictor:14s} at push end {r.end_error_m:.3f} m from the true box; next visual update "
        f"{'none' if r.visual_error_m is None else f'{r.visual_error_m:.3f} m'} ({r.observe_outcome}); "
        f"identity kept {r.identity_kept}, {r.status.value if r.status else None}; "
        f"{r.contact_calls} estimated-contact ticks ({r.contact_on_box} with MuJoCo foot-box contact), "
        f"FK foot vs true foot mean {fk.mean() * 1e3:.1f} mm max {fk.max() * 1e3:.1f} mm; "
        f"sim {r.sim_s:.1f} s, wall {r.wall_s:.1f} s"
    )


def test_proprioceptive_beats_open_loop_on_the_robots_own_estimates() -> None:
    prop, open_loop = _push_once("proprioceptive"), _push_once("open_loop")
    print(f"\nplant: {prop.plant}")
    print(_line(prop))
    print(_line(open_loop))
    assert not prop.nominal_plant and not open_loop.nominal_plant  # randomize.robot is in effect
    for r in (prop, open_loop):
        assert r.true_world is not None and r.predicted_world is not None, f"{r.predictor}: no push ended"
        # the estimator fired during the push, and mostly while the foot really was on the box
        assert r.contact_calls >= 10 and r.contact_on_box >= 0.8 * r.contact_calls, _line(r)
        assert max(r.foot_fk_errors_m) > 0.0  # an estimate, not the sim's foot
    assert prop.true_world is not None and open_loop.true_world is not None
    # the same physical push in both runs (the predictor does not act on the robot until end_push)
    np.testing.assert_allclose(prop.true_world, open_loop.true_world, atol=1e-3)
    assert prop.end_error_m <= PROPRIOCEPTIVE_MAX_M, _line(prop)
    assert open_loop.end_error_m - prop.end_error_m >= MARGIN_M, (_line(prop), _line(open_loop))
    # at the next visual update: re-detected near the prediction, under its first id
    assert prop.visual_error_m is not None and prop.visual_error_m <= PROPRIOCEPTIVE_MAX_M, _line(prop)
    assert prop.identity_kept and prop.status is ObjectStatus.VISIBLE, _line(prop)
    if open_loop.visual_error_m is not None:  # the baseline may not re-associate at all
        assert open_loop.visual_error_m > prop.visual_error_m, _line(open_loop)


def _calls_in(path: Path, func: str) -> str:
    """Source of the function ``func`` in ``path`` (any class)."""
    tree = ast.parse(path.read_text())
    (node,) = [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == func]
    return ast.get_source_segment(path.read_text(), node) or ""


def test_tracker_inputs_are_robot_side_estimates() -> None:
    """The two lines the docstring names: contact = the estimator's flag, foot = nominal-model FK of
    the measured joints placed with the robot's estimated body pose; the executor forwards them."""
    tick = _calls_in(ROOT / "pedipush/runtime/control_task.py", "tick")
    assert "est = self.estimator.update(state)" in tick and "est.in_contact" in tick
    tripod = _calls_in(ROOT / "pedipush/runtime/control_task.py", "_tripod_estimate")
    assert "self.rigid.config(state.body.position, state.body.quaternion, state.joints.position)" in tripod
    assert "feet = self.rigid.foot_positions(q)" in tripod
    push = _calls_in(ROOT / "pedipush/planning/executor.py", "_on_push")
    assert "if fb.in_contact and fb.foot_position is not None:" in push
    assert "self.tracker.contact(oid, fb.foot_position)" in push
    session = (ROOT / "pedipush/runtime/session.py").read_text()
    assert "ResidualContactEstimator(cfg.control.contact, self.rigid" in session
    assert "self.rigid = RigidBodyModel()" in session  # the nominal description, not the plant
