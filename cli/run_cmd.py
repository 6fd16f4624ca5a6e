"""``pedipush dry-run`` (the main job, in the sim) and ``pedipush run`` (same runtime, other robots)."""

from __future__ import annotations

import time
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from cli.common import EXIT_FAILED, ConfigOpt, JsonOpt, SetOpt, console, fail, guarded, print_json


class PolicyChoice(str, Enum):
    model = "model"
    learned = "learned"


class PredictorChoice(str, Enum):
    proprioceptive = "proprioceptive"
    open_loop = "open_loop"


class RobotChoice(str, Enum):
    sim = "sim"
    spot = "spot"
    fake = "fake"


def _overrides(
    sets: list[str] | None,
    policy: PolicyChoice | None,
    predictor: PredictorChoice | None,
    realtime: bool,
    extra: list[str],
) -> list[str]:
    out = list(sets or [])
    if policy is not None:
        out.append(f"control.policy={'model_based' if policy is PolicyChoice.model else 'learned'}")
    if predictor is not None:
        out.append(f"tracking.predictor={predictor.value}")
    if realtime:
        out += ["runtime.mode=realtime", "sim.realtime=true"]
    return out + extra


def _default_out(scene: str) -> Path:
    return Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{scene}"


def _print_table(summary: dict[str, Any]) -> None:
    from rich.table import Table

    table = Table(title=f"{summary['scene']}: {'success' if summary['success'] else 'FAILED'}")
    for col in (
        "#",
        "kind",
        "outcome",
        "expected",
        "pushes",
        "prediction err [m]",
        "tracking err [m]",
        "id kept",
    ):
        table.add_column(col)
    for o in summary["objects"]:
        errs = ", ".join(f"{e:.3f}" for e in o["prediction_errors_m"]) or "-"
        trk = "-" if o["final_tracking_error_m"] is None else f"{o['final_tracking_error_m']:.3f}"
        style = "green" if o["success"] else "red"
        table.add_row(
            str(o["index"]),
            o["kind"],
            f"[{style}]{o['outcome']}[/]",
            o["expected"],
            str(o["pushes"]),
            errs,
            trk,
            "yes" if o["identity_kept"] else "no",
        )
    console.print(table)
    for o in summary["objects"]:  # reasons below the table: they are sentences, not cells
        if o["executor_reason"]:
            console.print(f"  #{o['index']} {o['kind']}: {o['executor_reason']}")
    console.print(
        f"climbed: {summary['climbed']}   sim time {summary['sim_time_s']:.1f} s   "
        f"wall time {summary['wall_time_s']:.1f} s"
        + (f"   failure: {summary['failure']}" if summary["failure"] else "")
    )
    rates = "  ".join(
        f"{k} p99 {v['p99_ms']:.1f} ms ({v['overruns']} overruns)" for k, v in summary["rates"].items()
    )
    console.print(f"rates: {rates}")
    if summary.get("out_dir"):
        console.print(f"recorded to {summary['out_dir']} (summary.json, events.jsonl, snapshots/, run.rrd)")


def run_sim(
    scene_path: Path | None,
    configs: list[Path] | None,
    sets: list[str],
    out: Path | None,
    plan: str | None,
    show_progress: bool,
    rerun: bool = True,
) -> dict[str, Any]:
    """Build the sim backend, run one push session with ground truth, return the summary."""
    from pedipush.config import load_config, load_scene
    from pedipush.eval.outcome import Tolerances
    from pedipush.eval.trial import IdentityMatcher, trial_objects, trial_summary
    from pedipush.runtime.session import PushSession, RunOptions
    from sim_backend.backend import open_sim_backend
    from sim_backend.ground_truth import SimGroundTruth

    if plan is not None:
        _check_plan(plan)
    if scene_path is not None:
        sets = [f"sim.scene={scene_path}", *sets]
    cfg = load_config(configs or [], sets)
    scene = load_scene(cfg.sim.scene)
    out_dir = out or _default_out(scene.name)
    backend = open_sim_backend(cfg, scene)
    truth = SimGroundTruth(backend.handle)
    matcher = IdentityMatcher(truth)
    status = console.status("starting", spinner="dots") if show_progress else None

    def progress(line: str) -> None:
        if status is not None:
            status.update(f"[bold]{scene.name}[/] t={backend.clock.now_s():6.1f} s  {line}")

    opts = RunOptions(
        out_dir=out_dir,
        plan=plan,
        timeout_s=cfg.eval.trial_timeout_s,
        rerun=rerun,
        progress=progress,
        on_plan=matcher,
    )
    _preload_recorder()
    session: PushSession | None = None
    try:
        session = PushSession(cfg, backend, scene.camera, opts)
        if status is not None:
            status.start()
        try:
            result = session.run()
        finally:
            if status is not None:
                status.stop()
        objects = trial_objects(
            result, truth, matcher.ids, Tolerances(cfg.eval.edge_tolerance_m, cfg.eval.tracking_tolerance_m)
        )
        summary = trial_summary(scene.name, result, objects)
        session.close(summary)
    finally:
        if session is not None:
            session.shutdown()  # perception worker and recorder process, whatever happened
        backend.close()  # stops a realtime physics thread even when the run raised
    return summary


def register(app: typer.Typer, bench_app: typer.Typer) -> None:
    @app.command("dry-run")
    @guarded
    def dry_run(
        scene: Annotated[
            Path | None, typer.Option("--scene", help="Scene file (default: configs/scenes/default.yaml).")
        ] = None,
        policy: Annotated[PolicyChoice | None, typer.Option(help="Pedipulation policy.")] = None,
        predictor: Annotated[
            PredictorChoice | None, typer.Option(help="Object predictor during pushes.")
        ] = None,
        realtime: Annotated[
            bool, typer.Option("--realtime", help="Run against the wall clock (threads).")
        ] = False,
        out: Annotated[
            Path | None, typer.Option("--out", help="Run directory (default: runs/<time>-<scene>).")
        ] = None,
        plan: Annotated[str | None, typer.Option("--plan", help="Explicit plan: ID:left,ID:right …")] = None,
        trial: Annotated[int, typer.Option(help="Trial index (seed = scene seed + trial).")] = 0,
        no_rerun: Annotated[bool, typer.Option("--no-rerun", help="Skip the .rrd recording.")] = False,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        json_out: JsonOpt = False,
    ) -> None:
        """The main job in the MuJoCo sim: perceive, plan, push the clutter aside, climb."""
        sets = _overrides(set_, policy, predictor, realtime, [f"sim.trial={trial}"])
        summary = run_sim(scene, config, sets, out, plan, show_progress=not json_out, rerun=not no_rerun)
        if json_out:
            print_json(summary)
        else:
            _print_table(summary)
        if not summary["success"]:
            raise typer.Exit(EXIT_FAILED)

    @app.command("run")
    @guarded
    def run(
        robot: Annotated[RobotChoice, typer.Option("--robot", help="Backend to run on.")] = RobotChoice.sim,
        scene: Annotated[
            Path | None,
            typer.Option("--scene", help="Sim scene; with --robot spot: the scene a fake Spot serves."),
        ] = None,
        hostname: Annotated[str | None, typer.Option(help="Spot hostname or IP.")] = None,
        port: Annotated[int | None, typer.Option(help="Spot API port (a fake Spot's port).")] = None,
        ca_cert: Annotated[Path | None, typer.Option("--ca-cert", help="Robot CA certificate (PEM).")] = None,
        out: Annotated[Path | None, typer.Option("--out")] = None,
        plan: Annotated[str | None, typer.Option("--plan")] = None,
        no_rerun: Annotated[bool, typer.Option("--no-rerun", help="Skip the .rrd recording.")] = False,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        json_out: JsonOpt = False,
    ) -> None:
        """Run the same runtime on a robot backend (sim, spot or the in-memory fake)."""
        if robot is RobotChoice.sim:
            summary = run_sim(scene, config, list(set_ or []), out, plan, show_progress=not json_out,
                              rerun=not no_rerun)
            print_json(summary) if json_out else _print_table(summary)
            if not summary["success"]:
                raise typer.Exit(EXIT_FAILED)
            return
        sets = list(set_ or []) + ([f"spot.ca_cert={ca_cert}"] if ca_cert else [])
        summary = run_hardware(robot, hostname, port, config, sets, out, plan, json_out, scene=scene,
                               rerun=not no_rerun)
        if json_out:
            print_json(summary)
        if summary.get("failure"):
            raise typer.Exit(EXIT_FAILED)


def _check_plan(plan: str) -> None:
    """A malformed --plan is a usage error before anything is built (ids are checked later)."""
    from pedipush.planning.task_plan import PlanError, parse_plan_spec

    try:
        parse_plan_spec(plan)
    except PlanError as e:
        raise fail(f"--plan: {e}") from None


def _preload_recorder() -> None:
    """Import the recorder's plotting stack now: a first import mid-run (the plan snapshot) holds
    the interpreter for about a second, which starves a real robot's 333 Hz streams."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.patches
    import matplotlib.pyplot


def run_hardware(
    robot: RobotChoice,
    hostname: str | None,
    port: int | None,
    configs: list[Path] | None,
    sets: list[str],
    out: Path | None,
    plan: str | None,
    quiet: bool,
    scene: Path | None = None,
    rerun: bool = True,
) -> dict[str, Any]:
    """The runtime on the Spot driver or the fake backend (no ground truth: the world model is reported).

    With ``--robot spot --scene S`` the robot is a fake Spot serving S: depth comes from its
    front ZED-equivalent image source and the scene's camera model is used for visibility.
    """
    from hal.registry import open_backend
    from pedipush.config import load_config, load_scene
    from pedipush.runtime.session import PushSession, RunOptions
    from pedipush.scene import CameraSpec

    scene_camera = None
    if plan is not None:
        _check_plan(plan)
    head = [f"backend={robot.value}"]
    if robot is RobotChoice.spot and scene is not None:
        from sim_backend.fake_spot.zed_source import ZED_SOURCE

        scene_camera = load_scene(scene).camera
        head += ["spot.camera=body", f"spot.depth_sources=[{ZED_SOURCE}]"]  # --set may override
    sets = [*head, *sets]
    if hostname:
        sets.append(f"spot.hostname={hostname}")
    if port:
        sets.append(f"spot.port={port}")
    if robot is RobotChoice.spot:
        sets.append("runtime.mode=realtime")
    cfg = load_config(configs or [], sets)
    if robot is RobotChoice.spot and not cfg.spot.hostname:
        raise fail("--hostname is required for --robot spot")
    if robot is RobotChoice.spot:
        from drivers.spot.backend import camera_spec

        spec = camera_spec(cfg, scene_camera)
    else:
        spec = CameraSpec()
    backend = open_backend(robot.value, cfg)
    out_dir = out or _default_out(robot.value)
    status = None if quiet else console.status("starting", spinner="dots")

    def progress(line: str) -> None:
        if status is not None:
            status.update(f"[bold]{robot.value}[/] t={backend.clock.now_s():6.1f} s  {line}")

    opts = RunOptions(out_dir=out_dir, plan=plan, timeout_s=cfg.eval.trial_timeout_s, progress=progress,
                      rerun=rerun)
    _preload_recorder()
    session: PushSession | None = None
    try:
        session = PushSession(cfg, backend, spec, opts)
        if status is not None:
            status.start()
        result = session.run()
    except BaseException:
        if session is not None:
            session.shutdown()  # the summary below is never written: stop the child processes now
        raise
    finally:
        if status is not None:
            status.stop()
        report = getattr(backend.robot, "stream_report", None)
        stream = report(all_activations=True) if report is not None else {}
        backend.close()
    summary = {
        "robot": robot.value,
        "success": result.success_run,
        "failure": result.failure or None,
        "climbed": result.climbed,
        "tasks": [
            {
                "object": r.task.object_id,
                "outcome": r.outcome.value if r.outcome else None,
                "reason": r.reason,
                "pushes": r.pushes,
                "prediction_errors_m": r.prediction_errors_m,
            }
            for r in result.records
        ],
        "objects": [
            {
                "id": o.id,
                "center": o.box.center.tolist(),
                "predicted_center": None if o.predicted_box is None else o.predicted_box.center.tolist(),
                "initial_center": None if o.id not in result.initial_ids
                else result.initial_ids[o.id].center.tolist(),  # when the plan was made
                "movability": o.movability.value,
                "status": o.status.value,
            }
            for o in result.world.objects()
        ],
        "sim_time_s": round(result.sim_time_s, 3),
        "wall_time_s": round(result.wall_time_s, 3),
        "rates": result.rates,
        "joint_stream": stream,
    }
    session.close(summary)
    if not quiet:
        console.print(summary)
    return summary
