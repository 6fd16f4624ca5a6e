"""Contact estimator in the sim (torque + encoder noise): free swings, known foot forces, light frame.

Default suite: a small sample. ``-m slow``: the acceptance figures (100 free swings, 10 trials per
force, 20 frame pushes). Confusion counts and delays are printed (run with -s).
"""

from __future__ import annotations

import numpy as np
import pytest

from cli.bench.contact_harness import force_steps, frame_push, free_swings
from cli.bench.control_harness import open_control_sim
from pedipush.config import load_config


@pytest.fixture(scope="module")
def cfg():  # type: ignore[no-untyped-def]
    c = load_config()
    assert c.sim.joint_torque_noise_nm > 0 and c.sim.encoder_noise_rad > 0  # not perfect data
    return c


def _check(cfg, swings: int, per_force: int, frames: int) -> None:  # type: ignore[no-untyped-def]
    c = cfg.control.contact
    fs = free_swings(open_control_sim(cfg, seed=3), "fr", swings, np.random.default_rng(3))
    forces = [5.0, 10.0, 20.0, 30.0]
    trials = force_steps(open_control_sim(cfg, seed=4), "fr", forces, per_force, np.random.default_rng(4))
    pushes = [frame_push(cfg, k) for k in range(frames)]
    touched = [p for p in pushes if p.true_contact]
    tp = sum(t.delay_s is not None for t in trials if t.force_n >= 10) + sum(p.detected for p in touched)
    fn = sum(t.delay_s is None for t in trials if t.force_n >= 10) + sum(not p.detected for p in touched)
    fp = fs.false_positive_swings + sum(p.false_before_contact for p in pushes)
    tn = fs.swings - fs.false_positive_swings
    head = f"{c.method}, K_O {c.observer_gain_per_s}/s, {c.rate_hz:g} Hz, threshold {c.threshold_nm} N·m"
    print(f"\ncontact ({head})")
    print(f"confusion (forces >= 10 N + frame pushes vs free swings): TP {tp} FN {fn} FP {fp} TN {tn}")
    for f in forces:
        ds = [t.delay_s for t in trials if t.force_n == f]
        hit = [1e3 * d for d in ds if d is not None]
        print(
            f"  {f:4.0f} N: detected {len(hit)}/{len(ds)}, delay ms "
            f"{'-' if not hit else f'mean {np.mean(hit):.0f} max {max(hit):.0f}'}"
        )
    frame_delays = [round(1e3 * p.delay_s) for p in touched if p.delay_s is not None]
    print(
        f"  light frame: detected {sum(p.detected for p in touched)}/{len(touched)} pushes "
        f"(of {len(pushes)}), delay ms {frame_delays}"
    )
    assert fs.false_positive_swings == 0
    for t in trials:
        if t.force_n >= 10:
            # ≤ 60 ms, three 20 ms ticks: the delay is a sum of tick times (60 ms read 0.0600000000000005)
            assert t.delay_s is not None and round(t.delay_s, 6) <= 0.060, t
    assert len(touched) == len(pushes)
    assert sum(p.detected for p in touched) >= 0.9 * len(touched)


def test_contact_estimator_sample(cfg) -> None:  # type: ignore[no-untyped-def]
    _check(cfg, swings=10, per_force=2, frames=2)


@pytest.mark.slow
def test_contact_estimator_acceptance(cfg) -> None:  # type: ignore[no-untyped-def]
    _check(cfg, swings=100, per_force=10, frames=20)
