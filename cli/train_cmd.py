"""``pedipush train-policy``: train, export and (optionally) ship the learned pedipulation policy."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from cli.common import ConfigOpt, JsonOpt, SetOpt, console, guarded, out, print_json


def physics_factory(cfg: Any) -> Any:
    """The training physics (sim_backend) for ``train_policy``: (env preset, foot force, seed) → env."""
    from sim_backend.training_env import PedipulationTrainingEnv, TrainingEnvSettings

    def make(env: Any, force_n: float, seed: int) -> PedipulationTrainingEnv:
        settings = TrainingEnvSettings.from_sim(
            cfg.sim,
            num_envs=env.num_envs,
            foot_force_max_n=force_n,
            stairs_fraction=env.stairs_fraction,
            on_stairs_fraction=env.on_stairs_fraction,
            on_stairs_front_m=env.on_stairs_front_m,
        )
        return PedipulationTrainingEnv(settings, cfg.robot, seed=seed)

    return make


def register(app: typer.Typer, bench_app: typer.Typer) -> None:
    del bench_app

    @app.command("train-policy")
    @guarded
    def train_policy_cmd(
        preset: Annotated[
            str, typer.Option("--preset", help="cpu-small (this machine) or full (GPU box).")
        ] = "cpu-small",
        out_dir: Annotated[Path, typer.Option("--out", help="Run directory (checkpoints, TensorBoard).")] = Path(
            "runs/policy"
        ),
        resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out.")] = False,
        limit: Annotated[
            int | None, typer.Option("--limit-iterations", min=1, help="Cap BC rounds / PPO iterations (smoke run).")
        ] = None,
        num_envs: Annotated[int | None, typer.Option("--num-envs", min=1, help="Override the preset's envs.")] = None,
        seed: Annotated[int | None, typer.Option("--seed")] = None,
        ship: Annotated[
            Path | None, typer.Option("--ship", help="Copy the exported policy + config + metrics here.")
        ] = None,
        json_out: JsonOpt = False,
        config: ConfigOpt = None,
        sets: SetOpt = None,
    ) -> None:
        """Behaviour cloning / DAgger from the model-based controller, PPO fine-tuning (rsl-rl),
        TorchScript + ONNX export with the sidecar LearnedPedipulator reads."""
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        from pedipush.config import ConfigError, load_config
        from pedipush.control.training.pipeline import ship_policy, train_policy
        from pedipush.control.training.presets import PRESETS

        if preset not in PRESETS:
            raise ConfigError("--preset", "", f"got {preset!r}; allowed: {', '.join(PRESETS)}")
        if resume and not out_dir.is_dir():
            raise ConfigError(str(out_dir), "", "--resume needs an existing run directory")
        cfg = load_config(config or [], sets or [])
        p = PRESETS[preset]
        upd: dict[str, Any] = {}
        if num_envs is not None:
            upd["env"] = p.env.model_copy(update={"num_envs": num_envs})
        if seed is not None:
            upd["seed"] = seed
        p = p.model_copy(update=upd)
        bar = Progress(
            TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
            TextColumn("reward {task.fields[reward]:.2f}  tracking {task.fields[rms]}"), TimeElapsedColumn(),
            console=console, disable=json_out,
        )  # fmt: skip
        tasks: dict[str, Any] = {}

        def progress(stage: str, done: int, total: int, reward: float, rms: float) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total, reward=0.0, rms="–")
            rms_s = "–" if rms != rms else f"{100 * rms:.1f} cm"
            bar.update(tasks[stage], completed=done, total=total, reward=reward, rms=rms_s)

        with bar:
            res = train_policy(p, cfg, physics_factory(cfg), out_dir, resume=resume, progress=progress,
                               iterations_limit=limit)  # fmt: skip
        summary: dict[str, Any] = {"policy": str(res.policy), "onnx": str(res.onnx), "run_dir": str(res.run_dir),
                                   "wall_time_s": res.metrics["wall_time_s"]}  # fmt: skip
        bc = res.metrics["bc_rounds"]
        if bc:
            summary["bc_last_round"] = bc[-1]
        if res.metrics["ppo"]:
            summary["ppo_last_iteration"] = res.metrics["ppo"][-1]
        if ship is not None:
            command = "pedipush " + " ".join(shlex.quote(a) for a in sys.argv[1:])
            summary["shipped"] = str(ship_policy(res, ship, command))
        if json_out:
            print_json(summary)
        else:
            for k, v in summary.items():
                out.print(f"{k}: {v}")
