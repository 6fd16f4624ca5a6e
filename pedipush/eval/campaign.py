"""An evaluation campaign: many trials (scene × trial × mode), each isolated in its own process.

A campaign directory holds ``campaign.json`` (the trial list, so ``--resume DIR`` needs nothing
else), ``scenes/`` (generated scene files), ``trials/<id>.json`` (one results.json entry per
finished trial, written as it finishes), ``logs/<id>.log`` (each trial process's output) and
``campaign.log`` (``start``/``done`` lines). Every trial runs in a fresh process (forked from a
fork server that has the trial code imported) under a wall-clock limit: a crash, a fall or a
timeout is that trial's outcome and the others go on. The local pool and Ray run the same per-trial function.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import multiprocessing.context
import multiprocessing.process
import os
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from pedipush.config import SCENES_DIR, ConfigError, load_scene
from pedipush.eval.generator import EVAL_SEED_MIN, Distribution, generate_scenes, write_scenes
from pedipush.scene import ObjectKind

log = logging.getLogger(__name__)

#: mode name in results.json → the config override that selects it
MODES: dict[str, str] = {
    "closed-loop": "tracking.predictor=proprioceptive",
    "open-loop": "tracking.predictor=open_loop",
}
#: wall-clock limit of one trial process (the sim's own limit is ``eval.trial_timeout_s`` in sim time)
DEFAULT_TRIAL_WALL_TIMEOUT_S = 1800.0
#: seconds between a polite SIGTERM and SIGKILL when a trial process is stopped
KILL_GRACE_S = 5.0
#: how often a waiting trial thread looks at its process
POLL_S = 0.2
#: seconds to wait for a TCP answer from the Ray head before giving up
RAY_CONNECT_TIMEOUT_S = 5.0
#: first seed of the ``paper`` and ``distribution`` presets (the evaluation range)
PRESET_SEED = EVAL_SEED_MIN
#: seeds of the paper preset's kind groups are this far apart
PAPER_KIND_SEED_STRIDE = 100_000
#: the paper's objects (box, paint can, weighted crate, metal frame) and the static check (rock)
PAPER_KINDS = (ObjectKind.BOX, ObjectKind.CAN, ObjectKind.CRATE, ObjectKind.FRAME, ObjectKind.ROCK)
PAPER_TRIALS_PER_KIND = 10
DISTRIBUTION_SCENES = 100
#: smoke preset: two shipped scenes with two object kinds (box, can), one trial each, both modes
SMOKE_SCENES = ("default.yaml", "walled-box-can.yaml")

CAMPAIGN_FILE = "campaign.json"
RESULTS_VERSION = 1
RESULTS_SCHEMA = Path(__file__).resolve().parent / "schemas" / "results.schema.json"
CAMPAIGN_VERSION = 1


class CampaignError(ValueError):
    """A campaign cannot be set up (bad directory, missing extra); ``str()`` is one line."""


@dataclass(frozen=True)
class CampaignTrial:
    """One trial of a campaign: a scene file, the trial index, the mode and the config layers."""

    scene: str  # scene file path
    scene_name: str
    trial: int
    mode: str
    overrides: tuple[str, ...] = ()
    config_files: tuple[str, ...] = ()
    record: bool = False

    @property
    def id(self) -> str:
        return f"{self.scene_name}.{self.mode}.{self.trial:03d}"

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> CampaignTrial:
        return cls(
            scene=str(data["scene"]),
            scene_name=str(data["scene_name"]),
            trial=int(data["trial"]),
            mode=str(data["mode"]),
            overrides=tuple(data.get("overrides", ())),
            config_files=tuple(data.get("config_files", ())),
            record=bool(data.get("record", False)),
        )


@dataclass(frozen=True)
class Campaign:
    """What to run; written to ``campaign.json`` so that ``--resume`` repeats it exactly."""

    trials: tuple[CampaignTrial, ...]
    timeout_s: float = DEFAULT_TRIAL_WALL_TIMEOUT_S
    preset: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "version": CAMPAIGN_VERSION,
            "preset": self.preset,
            "timeout_s": self.timeout_s,
            "meta": self.meta,
            "trials": [t.to_json() for t in self.trials],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Campaign:
        return cls(
            trials=tuple(CampaignTrial.from_json(t) for t in data["trials"]),
            timeout_s=float(data.get("timeout_s", DEFAULT_TRIAL_WALL_TIMEOUT_S)),
            preset=data.get("preset"),
            meta=dict(data.get("meta", {})),
        )


# --------------------------------------------------------------------------- building campaigns
def parse_modes(mode: str) -> tuple[str, ...]:
    """``closed-loop`` | ``open-loop`` | ``both`` → the mode names."""
    if mode == "both":
        return tuple(MODES)
    if mode not in MODES:
        raise ConfigError("--mode", mode, f"unknown mode; allowed: {', '.join(MODES)}, both")
    return (mode,)


def build_campaign(
    scenes: Sequence[Path],
    trials: int,
    modes: Sequence[str],
    seed: int | None = None,
    overrides: Sequence[str] = (),
    config_files: Sequence[Path] = (),
    timeout_s: float = DEFAULT_TRIAL_WALL_TIMEOUT_S,
    record: bool = False,
    preset: str | None = None,
) -> Campaign:
    """``trials`` trials per scene file and mode; ``seed`` replaces each scene's base seed."""
    if trials < 1:
        raise ConfigError("--trials", str(trials), "must be at least 1")
    if not scenes:
        raise ConfigError("pedipush eval", "", "no scenes: give scene files, --generate N or --preset")
    names: dict[str, Path] = {}
    out = []
    for path in scenes:
        scene = load_scene(path)  # a bad file fails here, before anything runs
        if scene.name in names:
            raise ConfigError(str(path), "name", f"{scene.name!r} is also the name of {names[scene.name]}")
        names[scene.name] = path
        base = list(overrides) + ([f"sim.seed={seed}"] if seed is not None else [])
        for mode in modes:
            for k in range(trials):
                out.append(
                    CampaignTrial(
                        scene=str(Path(path).resolve()),
                        scene_name=scene.name,
                        trial=k,
                        mode=mode,
                        overrides=(*base, MODES[mode]),
                        config_files=tuple(str(Path(c).resolve()) for c in config_files),
                        record=record,
                    )
                )
    meta = {"trials_per_scene": trials, "modes": list(modes), "seed": seed, "scenes": len(scenes)}
    return Campaign(tuple(out), timeout_s, preset, meta)


def generate_set(out_dir: Path, n: int, seed: int, dist: Distribution | None = None) -> list[Path]:
    """Generate ``n`` scenes into ``out_dir/scenes`` and return their files."""
    return write_scenes(generate_scenes(n, seed, dist), out_dir / "scenes")


def preset_scenes(preset: str, out_dir: Path) -> tuple[list[Path], int]:
    """(scene files, trials per scene) of a preset; generated scenes go under ``out_dir/scenes``."""
    if preset == "smoke":
        return [SCENES_DIR / name for name in SMOKE_SCENES], 1
    if preset == "paper":
        paths: list[Path] = []
        for i, kind in enumerate(PAPER_KINDS):
            dist = replace(Distribution(), kinds=(kind,), objects=(1, 1))
            seed = PRESET_SEED + i * PAPER_KIND_SEED_STRIDE
            paths += generate_set(out_dir, PAPER_TRIALS_PER_KIND, seed, dist)
        return paths, 1
    if preset == "distribution":
        return generate_set(out_dir, DISTRIBUTION_SCENES, PRESET_SEED), 1
    raise ConfigError("--preset", preset, "unknown preset; allowed: smoke, paper, distribution")


# --------------------------------------------------------------------------- directory state
def save_campaign(out_dir: Path, campaign: Campaign) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "trials").mkdir(exist_ok=True)
    (out_dir / "logs").mkdir(exist_ok=True)
    _write_json(out_dir / CAMPAIGN_FILE, campaign.to_json())


def load_campaign(out_dir: Path) -> Campaign:
    """The campaign of a directory written by an earlier ``pedipush eval`` (for ``--resume``)."""
    path = out_dir / CAMPAIGN_FILE
    if not path.is_file():
        raise ConfigError(str(out_dir), "", f"not an eval directory (no {CAMPAIGN_FILE})")
    try:
        return Campaign.from_json(json.loads(path.read_text()))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ConfigError(str(path), "", f"unreadable campaign file: {e}") from None


def trial_path(out_dir: Path, trial: CampaignTrial) -> Path:
    return out_dir / "trials" / f"{trial.id}.json"


def finished_entries(out_dir: Path, campaign: Campaign) -> dict[str, dict[str, Any]]:
    """Entries of the campaign's trials already on disk (by trial id)."""
    done = {}
    for t in campaign.trials:
        p = trial_path(out_dir, t)
        if p.is_file():
            try:
                done[t.id] = json.loads(p.read_text())
            except json.JSONDecodeError:
                log.warning("%s is unreadable (a trial killed while writing?); it runs again", p)
    return done


def _write_json(path: Path, data: Any) -> None:
    """Write atomically (a kill never leaves half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_json_default) + "\n")
    os.replace(tmp, path)


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# --------------------------------------------------------------------------- one trial
def undecided_objects(scene_file: str) -> list[dict[str, Any]]:
    """The objects of a trial that ended before anything was judged (crash, wall-clock timeout)."""
    try:
        scene = load_scene(scene_file)
    except ConfigError:
        return []
    return [
        {
            "index": i,
            "kind": o.kind.value,
            "mass_kg": round(o.mass_kg, 3),
            "outcome": "not_cleared",
            "expected": "marked_static" if o.kind is ObjectKind.ROCK else "cleared",
            "success": False,
            "pushes": 0,
            "prediction_errors_m": [],
            "ground_truth_errors_m": [],
            "final_tracking_error_m": None,
            "identity_kept": False,
        }
        for i, o in enumerate(scene.objects)
    ]


def aborted_entry(trial: CampaignTrial, failure: str, wall_time_s: float) -> dict[str, Any]:
    """The results.json entry of a trial whose process crashed or ran out of wall-clock time."""
    seed = None
    expect = True
    try:
        scene = load_scene(trial.scene)
        seed_base = next((int(o.split("=", 1)[1]) for o in trial.overrides if o.startswith("sim.seed=")), scene.seed)
        seed, expect = seed_base + trial.trial, scene.expect_climb
    except (ConfigError, ValueError):
        pass
    return {
        "scene": trial.scene_name,
        "trial": trial.trial,
        "seed": seed,
        "mode": trial.mode,
        "objects": undecided_objects(trial.scene),
        "climbed": False,
        "success": False,
        "falls": 0,
        "sim_time_s": None,
        "wall_time_s": round(wall_time_s, 3),
        "failure": failure,
        "expect_climb": expect,
    }


def _run_in_this_process(trial: CampaignTrial, result_file: Path, out_dir: Path | None) -> int:
    """Body of a trial process: run the trial, write its entry; a Python error becomes a crash entry."""
    from pedipush.eval.runner import TrialSpec, run_trial

    t0 = time.monotonic()
    spec = TrialSpec(
        scene=Path(trial.scene),
        trial=trial.trial,
        overrides=trial.overrides,
        config_files=tuple(Path(c) for c in trial.config_files),
        robot="sim",
        out_dir=out_dir,
        record=trial.record,
    )
    try:
        entry = run_trial(spec)
    except ConfigError as e:
        entry = aborted_entry(trial, f"crash: bad input: {e}", time.monotonic() - t0)
    except Exception as e:  # the trial's crash is its recorded outcome, with the traceback in its log
        traceback.print_exc()
        entry = aborted_entry(trial, f"crash: {type(e).__name__}: {e}", time.monotonic() - t0)
    entry["mode"] = trial.mode
    entry["scene"] = trial.scene_name
    entry["trial"] = trial.trial
    _write_json(result_file, entry)
    return 0


def run_isolated(
    trial: CampaignTrial,
    timeout_s: float,
    log_file: Path | None = None,
    run_dir: Path | None = None,
    stop: threading.Event | None = None,
) -> dict[str, Any]:
    """Run one trial in its own process under a wall-clock limit; always returns an entry.

    The process is forked from a fork server that has already imported the trial's code (see
    :data:`TRIAL_PRELOAD`), so a trial starts in milliseconds instead of paying about 4 s of
    imports; it is still a fresh process per trial, with nothing shared but the imported modules.
    """
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="pedipush-trial-") as tmp:
        result_file = Path(tmp) / "result.json"
        log = log_file if log_file is not None else Path(tmp) / "trial.log"
        proc = _trial_context().Process(
            target=_trial_process_main,
            args=(trial.to_json(), str(result_file), None if run_dir is None else str(run_dir), str(log)),
            name=f"trial-{trial.id}",
        )
        proc.start()
        reason = ""
        while proc.is_alive():
            if time.monotonic() - t0 > timeout_s:
                reason = f"timeout: no result within the {timeout_s:.0f} s wall-clock limit"
            elif stop is not None and stop.is_set():
                reason = "crash: interrupted"
            if reason:
                _stop_process(proc)
                break
            proc.join(POLL_S)
        proc.join()
        wall = time.monotonic() - t0
        if not reason and result_file.is_file():
            entry: dict[str, Any] = json.loads(result_file.read_text())
            entry["process_wall_time_s"] = round(wall, 3)  # with the process start and the scene build
            return entry
        if not reason:
            reason = f"crash: trial process exited with code {proc.exitcode} and no result"
        return aborted_entry(trial, reason, wall)


#: modules the fork server imports once, before it forks trial processes
TRIAL_PRELOAD = ("pedipush.eval.runner", "sim_backend.backend")
_TRIAL_CONTEXT: multiprocessing.context.ForkServerContext | None = None
_TRIAL_CONTEXT_LOCK = threading.Lock()


def _trial_context() -> multiprocessing.context.ForkServerContext:
    """The process context of trial processes: a fork server with the trial code imported
    (started on first use, with this pedipush first on its path and MUJOCO_GL set)."""
    global _TRIAL_CONTEXT
    with _TRIAL_CONTEXT_LOCK:
        if _TRIAL_CONTEXT is None:
            os.environ.update({k: v for k, v in _child_env().items() if k in ("PYTHONPATH", "MUJOCO_GL")})
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(list(TRIAL_PRELOAD))
            _TRIAL_CONTEXT = ctx
        return _TRIAL_CONTEXT


def _trial_process_main(trial_json: dict[str, Any], result_file: str, run_dir: str | None, log_file: str) -> None:
    """Body of a trial process: its own session (so a stop reaches its children), its output in
    the trial's log, then the trial."""
    os.setsid()
    fd = os.open(log_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    logging.basicConfig(level=os.environ.get("PEDIPUSH_LOG", "WARNING").upper(), format="%(name)s: %(message)s")
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # a stop request unwinds (sim closed)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    trial = CampaignTrial.from_json(trial_json)
    _run_in_this_process(trial, Path(result_file), None if run_dir is None else Path(run_dir))


def _child_env() -> dict[str, str]:
    """The environment of a trial process: this one's, with this pedipush first on the path."""
    import pedipush

    root = str(Path(pedipush.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([root, *(p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p)])
    env.setdefault("MUJOCO_GL", "egl")
    return env


def _stop_process(proc: multiprocessing.process.BaseProcess) -> None:
    """SIGTERM the trial's process group, SIGKILL it after a grace period."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid or 0, sig)
        except (ProcessLookupError, PermissionError):
            if proc.is_alive():  # not yet its own session leader
                os.kill(proc.pid or 0, sig)
        proc.join(KILL_GRACE_S)
        if not proc.is_alive():
            return


# --------------------------------------------------------------------------- executors
OnDone = Callable[[CampaignTrial, dict[str, Any]], None]
OnStart = Callable[[CampaignTrial], None]


def run_local(
    out_dir: Path, trials: Sequence[CampaignTrial], timeout_s: float, jobs: int, on_start: OnStart, on_done: OnDone
) -> None:
    """Run ``trials`` with up to ``jobs`` trial processes at a time; Ctrl-C stops them all."""
    stop = threading.Event()

    def one(t: CampaignTrial) -> tuple[CampaignTrial, dict[str, Any]]:
        if stop.is_set():
            raise _Cancelled
        on_start(t)
        run_dir = out_dir / "runs" / t.id if t.record else None
        return t, run_isolated(t, timeout_s, out_dir / "logs" / f"{t.id}.log", run_dir, stop)

    pool = ThreadPoolExecutor(max_workers=max(1, jobs), thread_name_prefix="trial")
    futures: set[Future[tuple[CampaignTrial, dict[str, Any]]]] = {pool.submit(one, t) for t in trials}
    try:
        while futures:
            finished, futures = wait(futures, timeout=1.0, return_when=FIRST_COMPLETED)
            for f in finished:
                try:
                    t, entry = f.result()
                except _Cancelled:
                    continue
                if stop.is_set() and str(entry.get("failure", "")).endswith("interrupted"):
                    continue  # stopped by the user: not an outcome, it runs again on --resume
                on_done(t, entry)
    except BaseException:
        stop.set()
        for f in futures:
            f.cancel()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


class _Cancelled(Exception):
    pass


def _check_reachable(address: str) -> None:
    """Fail fast on a HOST:PORT nobody listens on (Ray itself retries for a minute)."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        return  # "auto", "ray://...": left to Ray
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as e:
        raise CampaignError(f"--ray {address}: no Ray cluster answers there ({e.strerror or e})") from None


def _ray_trial(trial_json: dict[str, Any], timeout_s: float) -> dict[str, Any]:
    """The Ray task: the same isolated trial process as the local pool, on a cluster node."""
    return run_isolated(CampaignTrial.from_json(trial_json), timeout_s)


def run_ray(
    address: str, trials: Sequence[CampaignTrial], timeout_s: float, on_start: OnStart, on_done: OnDone
) -> None:
    """Run ``trials`` as Ray tasks (one CPU each) on the cluster at ``address``."""
    try:
        import ray
    except ImportError:
        raise CampaignError("--ray needs Ray: install the cluster extra (pip install 'pedipush[cluster]')") from None
    _check_reachable(address)
    env = {k: v for k, v in _child_env().items() if k in ("PYTHONPATH", "MUJOCO_GL")}
    try:
        ray.init(address=address, runtime_env={"env_vars": env}, log_to_driver=False, ignore_reinit_error=True)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise CampaignError(f"--ray {address}: cannot connect to a Ray cluster: {e}") from None
    task = ray.remote(num_cpus=1, max_retries=0)(_ray_trial)
    refs = {}
    for t in trials:
        on_start(t)
        refs[task.remote(t.to_json(), timeout_s)] = t
    try:
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                t = refs[ref]
                try:
                    entry = ray.get(ref)
                except ray.exceptions.RayError as e:
                    entry = aborted_entry(t, f"crash: Ray task failed: {type(e).__name__}", 0.0)
                on_done(t, entry)
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        ray.shutdown()


# --------------------------------------------------------------------------- the campaign
def run_campaign(
    out_dir: Path,
    campaign: Campaign,
    jobs: int = 1,
    ray_address: str | None = None,
    on_start: OnStart | None = None,
    on_done: Callable[[CampaignTrial, dict[str, Any], bool], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the campaign's trials not yet on disk; return every entry in campaign order.

    ``on_done(trial, entry, resumed)`` is called for each entry, first for the ones found on disk.
    """
    done = finished_entries(out_dir, campaign)
    for t in campaign.trials:
        if t.id in done and on_done is not None:
            on_done(t, done[t.id], True)
    todo = [t for t in campaign.trials if t.id not in done]
    lock = threading.Lock()
    journal = out_dir / "campaign.log"

    def started(t: CampaignTrial) -> None:
        with lock, journal.open("a") as f:
            f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} start {t.id}\n")
        if on_start is not None:
            on_start(t)

    def finished(t: CampaignTrial, entry: dict[str, Any]) -> None:
        with lock:
            _write_json(trial_path(out_dir, t), entry)
            with journal.open("a") as f:
                f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} done {t.id} success={entry.get('success')}\n")
            done[t.id] = entry
        if on_done is not None:
            on_done(t, entry, False)

    if todo:
        log.info(
            "campaign: %d of %d trials to run (%s)",
            len(todo),
            len(campaign.trials),
            f"Ray at {ray_address}" if ray_address else f"{jobs} local job(s)",
        )
        if ray_address:
            run_ray(ray_address, todo, campaign.timeout_s, started, finished)
        else:
            run_local(out_dir, todo, campaign.timeout_s, jobs, started, finished)
    return [done[t.id] for t in campaign.trials if t.id in done]


def started_trials(out_dir: Path) -> list[str]:
    """Trial ids in the order their processes were started (from ``campaign.log``)."""
    p = out_dir / "campaign.log"
    if not p.is_file():
        return []
    return [
        line.split()[2] for line in p.read_text().splitlines() if len(line.split()) >= 3 and line.split()[1] == "start"
    ]


# --------------------------------------------------------------------------- outputs
def results_document(entries: Sequence[dict[str, Any]], campaign: Campaign | None = None) -> dict[str, Any]:
    """The results.json object (shared/SCENES.md) for ``entries``."""
    from pedipush import __version__
    from pedipush.eval.metrics import summarize

    doc: dict[str, Any] = {"version": RESULTS_VERSION, "pedipush_version": __version__, "trials": list(entries)}
    doc.update(summarize(entries))
    if campaign is not None:
        doc["campaign"] = {
            "preset": campaign.preset,
            "timeout_s": campaign.timeout_s,
            **campaign.meta,
            "planned_trials": len(campaign.trials),
        }
    return doc


def validate_results(doc: dict[str, Any]) -> None:
    """Raise ``jsonschema.ValidationError`` unless ``doc`` matches schemas/results.schema.json."""
    import jsonschema

    schema = json.loads(RESULTS_SCHEMA.read_text())
    registry = _schema_registry()
    jsonschema.Draft202012Validator(schema, registry=registry).validate(doc)


def _schema_registry() -> Any:
    """Every schema of schemas/ under its file name and ``$id`` (for cross-file ``$ref``)."""
    from referencing import Registry, Resource

    resources = []
    for p in sorted(RESULTS_SCHEMA.parent.glob("*.schema.json")):
        res = Resource.from_contents(json.loads(p.read_text()))
        resources.append((p.name, res))
        if res.id():
            resources.append((str(res.id()), res))
    return Registry().with_resources(resources)


def write_outputs(out_dir: Path, entries: Sequence[dict[str, Any]], campaign: Campaign | None = None) -> dict[str, Any]:
    """Write results.json, report.md and the three plots; return the results object."""
    from pedipush.eval.report import write_report

    doc = results_document(entries, campaign)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_json(out_dir / "results.json", doc)
    write_report(doc, out_dir)
    return doc
