"""``train_policy``: BC/DAgger warm start → PPO fine-tuning → TorchScript + ONNX export, resumable."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from pedipush.config import PedipushConfig
from pedipush.control.learned import PolicyIO
from pedipush.control.model_based import ModelBasedPedipulator
from pedipush.control.training.bc import collect, fit, student_fn
from pedipush.control.training.export import export_policy, make_sidecar
from pedipush.control.training.networks import freeze_normalizer, make_actor
from pedipush.control.training.ppo import PedipulationVecEnv, fine_tune, make_runner
from pedipush.control.training.presets import EnvPreset, TrainingPreset
from pedipush.control.training.task import PedipulationPhysics, PedipulationTask

log = logging.getLogger(__name__)

#: physics(env preset, foot_force_max_n, seed) — built by the caller (cli/)
PhysicsFactory = Callable[[EnvPreset, float, int], PedipulationPhysics]
#: progress(stage, done, total, reward, tracking RMS m)
Progress = Callable[[str, int, int, float, float], None]

STATE_FILE = "state.json"
#: The expert's tilt abort while training (the run-time default is 8°).
EXPERT_ABORT_TILT_DEG = 25.0
BC_ACTOR = "bc_actor.pt"


@dataclass
class TrainingResult:
    run_dir: Path
    policy: Path  # TorchScript
    onnx: Path
    metrics: dict[str, Any] = field(default_factory=dict)


def expert_control(cfg: PedipushConfig, preset: TrainingPreset) -> Any:
    """Control settings whose model-based expert uses the policy's PD gains on every joint, so
    its commands convert to position-only actions exactly (see training.expert), and keeps
    recovering a tilted tripod instead of aborting (an abort is hidden state the student cannot
    observe: its labels would contradict the leg flags)."""
    mb = cfg.control.model_based.model_copy(
        update={"kp_stance": preset.kp, "kd_stance": preset.kd, "kp_swing": preset.kp, "kd_swing": preset.kd,
                "abort_tilt_deg": EXPERT_ABORT_TILT_DEG}
    )  # fmt: skip
    return cfg.control.model_copy(update={"model_based": mb})


def _read_state(run_dir: Path) -> dict[str, Any]:
    f = run_dir / STATE_FILE
    if f.is_file():
        state: dict[str, Any] = json.loads(f.read_text())
        return state
    return _fresh_state()


def _fresh_state() -> dict[str, Any]:
    return {"bc_rounds_done": 0, "bc": [], "wall_s": 0.0}


def _write_state(run_dir: Path, state: dict[str, Any]) -> None:
    (run_dir / STATE_FILE).write_text(json.dumps(state, indent=1))


@contextmanager
def _quiet_expert() -> Iterator[None]:
    """The expert's tilt-abort warnings off: while it labels a falling student they are routine."""
    expert_log = logging.getLogger(ModelBasedPedipulator.__module__)
    level = expert_log.level
    expert_log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        expert_log.setLevel(level)


@_quiet_expert()
def train_policy(
    preset: TrainingPreset,
    cfg: PedipushConfig,
    physics: PhysicsFactory,
    run_dir: Path,
    resume: bool = False,
    progress: Progress | None = None,
    iterations_limit: int | None = None,
) -> TrainingResult:
    """Train a pedipulation policy with ``preset``; artefacts and TensorBoard logs in ``run_dir``.

    ``resume`` continues from the last finished BC round / PPO checkpoint in ``run_dir``.
    ``iterations_limit`` caps BC rounds, their rollout length and PPO iterations (a smoke run
    of a GPU-scale preset on a small machine)."""
    from torch.utils.tensorboard import SummaryWriter

    t_start = time.perf_counter()
    torch.manual_seed(preset.seed)
    torch.set_num_threads(preset.torch_threads)
    run_dir.mkdir(parents=True, exist_ok=True)
    state = _read_state(run_dir) if resume else _fresh_state()
    (run_dir / "preset.yaml").write_text(yaml.safe_dump(preset.model_dump(mode="json"), sort_keys=False))
    rate = cfg.runtime.rates_hz.control
    sidecar = make_sidecar(preset, cfg.robot, cfg.control.height_scan.num_points, rate)
    io = PolicyIO(sidecar)
    control = expert_control(cfg, preset)
    rng = np.random.default_rng(preset.seed)
    writer = SummaryWriter(str(run_dir / "bc"))
    bc = preset.bc
    rounds = bc.rounds if iterations_limit is None else min(bc.rounds, iterations_limit)

    # ---------------------------------------------------------------- behaviour cloning / DAgger
    bc_phys = physics(preset.env, bc.expert_force_max_n, preset.seed)
    task = PedipulationTask(bc_phys, io, preset, control, cfg.robot, seed=preset.seed)
    actor = make_actor(preset, task.obs_dim, 12)
    done = int(state["bc_rounds_done"])
    if done > 0:
        actor.load_state_dict(torch.load(run_dir / BC_ACTOR, weights_only=True))
        freeze_normalizer(actor)
    for r in range(done, rounds):
        beta = bc.beta[min(r, len(bc.beta) - 1)]
        student = None if r == 0 else student_fn(actor)

        def on_ep(k: int, tot: int, rew: float, rms: float, _r: int = r, _b: float = beta) -> None:
            if progress is not None:
                progress(f"DAgger round {_r + 1}/{rounds} (β={_b:g})", k, tot, rew, rms)

        steps = bc.steps_per_round if iterations_limit is None else min(bc.steps_per_round, preset.ppo.steps_per_env)
        x, y, w, stats = collect(task, student, beta, steps, rng, bc.dart_noise, on_ep, bc.phase_weights)
        np.savez_compressed(run_dir / f"bc_data_{r}.npz", x=x, y=y, w=w)
        data = [np.load(run_dir / f"bc_data_{k}.npz") for k in range(r + 1)]
        xs, ys = [d["x"] for d in data], [d["y"] for d in data]
        wts = [d["w"] if "w" in d else np.ones(len(d["x"]), np.float32) for d in data]  # a run from before weights
        fit_settings = bc if iterations_limit is None else bc.model_copy(update={"epochs": 1})
        if progress is not None:
            progress(f"fitting round {r + 1}/{rounds}", 0, 1, stats.mean_reward, stats.tracking_rms_m)
        mse = fit(actor, np.concatenate(xs), np.concatenate(ys), fit_settings, preset.seed + r, np.concatenate(wts))
        torch.save(actor.state_dict(), run_dir / BC_ACTOR)
        row = {"round": r, "beta": beta, "episodes": stats.episodes, "steps": stats.steps,
               "falls": stats.falls, "mean_episode_reward": stats.mean_reward,
               "tracking_rms_m": stats.tracking_rms_m, "samples": int(sum(len(v) for v in xs)), "mse": mse}  # fmt: skip
        for k, v in row.items():
            writer.add_scalar(f"BC/{k}", float(v), r)
        state["bc"].append(row)
        state["bc_rounds_done"] = r + 1
        _write_state(run_dir, state)
        log.info("BC round %d: %s", r, row)
    writer.close()

    # ---------------------------------------------------------------- PPO fine-tuning (rsl-rl)
    iters = preset.ppo.iterations if iterations_limit is None else min(preset.ppo.iterations, iterations_limit)
    ppo_history: list[dict[str, float]] = []
    final = actor
    if iters > 0:
        ppo_phys = physics(preset.env, preset.env.foot_force_max_n, preset.seed + 1000)
        ppo_task = PedipulationTask(ppo_phys, io, preset, control, cfg.robot, seed=preset.seed + 1000)
        env = PedipulationVecEnv(ppo_task, preset.model_dump(mode="json"))
        stdout_log = run_dir / "rsl_rl.log"
        runner = make_runner(env, preset, run_dir / "ppo", stdout_log)
        ckpts = sorted((run_dir / "ppo").glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
        if resume and ckpts:
            runner.load(str(ckpts[-1]))
            log.info("resumed PPO from %s", ckpts[-1])
        else:
            runner.alg.actor.load_state_dict(actor.state_dict())
        freeze_normalizer(runner.alg.actor)
        remaining = iters - (0 if runner.current_learning_iteration is None else runner.current_learning_iteration + 1)

        def on_it(k: int, tot: int, rew: float, rms: float) -> None:
            if progress is not None:
                progress("PPO fine-tuning", k, tot, rew, rms)

        if remaining > 0:
            ppo_history = fine_tune(runner, env, remaining, stdout_log, on_it)
        final = runner.alg.actor

    # ---------------------------------------------------------------- export
    final.eval()
    paths = export_policy(final, sidecar, run_dir / "export")
    state["wall_s"] = float(state.get("wall_s", 0.0)) + time.perf_counter() - t_start
    metrics = {"preset": preset.name, "wall_time_s": state["wall_s"], "bc_rounds": state["bc"],
               "ppo": ppo_history, "obs_dim": task.obs_dim, "iterations_limit": iterations_limit,
               "parameters": int(sum(p.numel() for p in final.parameters()))}  # fmt: skip
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=1))
    _write_state(run_dir, state)
    return TrainingResult(run_dir, paths["torchscript"], paths["onnx"], metrics)


def ship_policy(result: TrainingResult, dest: Path, command: str, stem: str = "pedipulation") -> Path:
    """Copy the exported TorchScript + ONNX policy, sidecars, preset and metrics into ``dest``
    (configs/policies/), with the command that reproduces them. Returns the TorchScript path."""
    import shutil

    dest.mkdir(parents=True, exist_ok=True)
    src = result.run_dir / "export"
    shutil.copy(src / "policy.pt", dest / f"{stem}.pt")
    shutil.copy(src / "policy.yaml", dest / f"{stem}.yaml")
    shutil.copy(src / "policy.onnx", dest / f"{stem}.onnx")
    shutil.copy(result.run_dir / "preset.yaml", dest / f"{stem}.training.yaml")
    metrics = dict(result.metrics)
    metrics["command"] = command
    (dest / f"{stem}.metrics.json").write_text(json.dumps(metrics, indent=1))
    return dest / f"{stem}.pt"
