"""The ``sim`` backend through the hal registry: roles, handle, lockstep clock, seeding."""

from __future__ import annotations

import numpy as np
import pytest

import hal
from pedipush.config import load_config, shipped_scenes
from sim_backend.backend import SimHandle

WALLED = next(p for p in shipped_scenes() if p.stem == "walled-box-can")


def test_open_backend_sim_gives_the_three_roles() -> None:
    backend = hal.open_backend("sim", load_config())
    try:
        assert backend.name == "sim"
        assert isinstance(backend.robot, hal.Robot) and isinstance(backend.camera, hal.DepthCamera)
        assert isinstance(backend.clock, hal.Clock) and isinstance(backend.handle, SimHandle)
        h: SimHandle = backend.handle
        assert h.scene.name == "default" and h.truth.objects[0].kind.value == "box"
        backend.clock.sleep_until(0.5)
        assert backend.clock.now_s() == pytest.approx(0.5) and h.world.time_s == pytest.approx(0.5)
        state = backend.robot.read_state()
        assert state.stamp_s == pytest.approx(0.5) and state.body.position[2] > 0.4
        frame = backend.camera.read_latest(0.2)
        assert frame is not None and frame.stamp_s == pytest.approx(0.5) and len(frame) > 1000
    finally:
        backend.close()
    with pytest.raises(hal.NotConnectedError):
        backend.camera.read_latest(1.0)


def _first_frame(trial: int, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    sets = [f"sim.scene={WALLED}", f"sim.trial={trial}"] + ([f"sim.seed={seed}"] if seed is not None else [])
    backend = hal.open_backend("sim", load_config([], sets))
    try:
        frame = backend.camera.read_latest(1.0)
        assert frame is not None
        return frame.points, backend.handle.truth.objects[1].center0
    finally:
        backend.close()


def test_trials_are_reproducible_and_differ() -> None:
    a_pts, a_obj = _first_frame(2)
    b_pts, b_obj = _first_frame(2)
    _, c_obj = _first_frame(3)
    _, d_obj = _first_frame(2, seed=99)
    assert np.array_equal(a_pts, b_pts) and np.array_equal(a_obj, b_obj)
    assert not np.array_equal(a_obj, c_obj) and not np.array_equal(a_obj, d_obj)
