"""Behaviour cloning with DAgger from ModelBasedPedipulator: the warm start that does most work."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from hal.types import FloatArray
from pedipush.control.training.networks import obs_dict
from pedipush.control.training.presets import BCSettings
from pedipush.control.training.task import PedipulationTask

log = logging.getLogger(__name__)

#: progress(done steps, total steps, mean episode reward, tracking RMS m)
Progress = Callable[[int, int, float, float], None]


@dataclass
class RoundStats:
    episodes: int  # finished in the round
    steps: int
    falls: int
    mean_reward: float  # per episode
    tracking_rms_m: float  # foot vs target while a leg is commanded (past the lift wait)


def collect(task: PedipulationTask, student: Callable[[FloatArray], FloatArray] | None, beta: float,
            steps_per_env: int, rng: np.random.Generator, dart_noise: float = 0.0,
            progress: Progress | None = None, phase_weights: dict[str, float] | None = None
            ) -> tuple[FloatArray, FloatArray, FloatArray, RoundStats]:  # fmt: skip
    """Roll out ``steps_per_env`` steps on every env with the DAgger mixture policy: at each step
    the expert's action (plus N(0, dart_noise²)) w.p. ``beta``, else the student's.

    Every step is labelled with the expert's clean action on the same observation and weighted
    by the expert's phase (``phase_weights``, default 1). Mixing per
    step (not per episode) keeps the expert's internal phase clock close to what the robot
    does, so its labels stay consistent with the observation."""
    n = task.n
    xs: list[FloatArray] = []
    ys: list[FloatArray] = []
    ws: list[FloatArray] = []
    weights = phase_weights or {}
    done_eps, falls = 0, 0
    ep_ret = np.zeros(n)
    returns: list[float] = []
    sq_err: list[float] = []
    for k in range(steps_per_env):
        x = task.obs_matrix()
        y = task.expert_actions()
        xs.append(x)
        ys.append(y)
        ws.append(np.array([weights.get(p, 1.0) for p in task.expert_phases()]))
        a = y + rng.normal(0.0, dart_noise, y.shape) if dart_noise > 0 else y.copy()
        if student is not None and beta < 1.0:
            use_student = rng.uniform(size=n) >= beta
            if use_student.any():
                a[use_student] = student(x)[use_student]
        info = task.step(a)
        ep_ret += info.reward
        e = info.tracking_err_m[np.isfinite(info.tracking_err_m)]
        sq_err += list(np.square(e))
        for i in np.flatnonzero(info.terminated | info.timeout):
            done_eps += 1
            falls += int(info.terminated[i])
            returns.append(float(ep_ret[i]))
            ep_ret[i] = 0.0
        if progress is not None and (k % 10 == 9 or k == steps_per_env - 1):
            rms = float(np.sqrt(np.mean(sq_err))) if sq_err else float("nan")
            progress(k + 1, steps_per_env, float(np.mean(returns)) if returns else float("nan"), rms)
    rms = float(np.sqrt(np.mean(sq_err))) if sq_err else float("nan")
    stats = RoundStats(done_eps, steps_per_env * n, falls, float(np.mean(returns)) if returns else float("nan"), rms)
    f32 = np.float32
    return np.concatenate(xs).astype(f32), np.concatenate(ys).astype(f32), np.concatenate(ws).astype(f32), stats


def fit(actor: torch.nn.Module, x: FloatArray, y: FloatArray, s: BCSettings, seed: int,
        w: FloatArray | None = None) -> float:  # fmt: skip
    """Weighted (``w`` per sample, default 1) regression of the actor's mean action onto the
    expert labels; returns the final epoch's weighted mean squared error. The observation
    normaliser is fitted on ``x`` first."""
    gen = torch.Generator().manual_seed(seed)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    wt = torch.ones(len(x)) if w is None else torch.from_numpy(w.astype(np.float32))
    wt = wt / wt.mean()
    from rsl_rl.modules import EmpiricalNormalization

    norm = EmpiricalNormalization(x.shape[1])  # refitted on the aggregated data set each round
    norm.train()
    norm.update(xt)
    state = norm.state_dict()
    state["_std"] = state["_std"].clamp(min=s.min_obs_std)
    norm.load_state_dict(state)
    norm.until = int(norm.count.item())  # frozen: PPO fine-tuning keeps the cloned input scaling
    actor.obs_normalizer = norm
    actor.train()
    params = [p for n, p in actor.named_parameters() if n.startswith("mlp.")]
    opt = torch.optim.AdamW(params, lr=s.learning_rate, weight_decay=s.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=s.epochs)
    loss_epoch = float("nan")
    for _epoch in range(s.epochs):
        perm = torch.randperm(len(xt), generator=gen)
        tot, cnt = 0.0, 0
        for k in range(0, len(xt), s.batch_size):
            idx = perm[k : k + s.batch_size]
            pred = actor(obs_dict(xt[idx]))
            loss = (wt[idx, None] * torch.square(pred - yt[idx])).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            tot += float(loss.item()) * len(idx)
            cnt += len(idx)
        sched.step()
        loss_epoch = tot / max(cnt, 1)
    actor.eval()
    return loss_epoch


def student_fn(actor: torch.nn.Module) -> Callable[[FloatArray], FloatArray]:
    """Batch inference of the actor's deterministic action."""

    def run(x: FloatArray) -> FloatArray:
        with torch.inference_mode():
            return np.asarray(actor(obs_dict(torch.from_numpy(x.astype(np.float32)))).numpy(), dtype=np.float64)

    return run
