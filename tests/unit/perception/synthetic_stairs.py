"""Synthetic stair clouds sampled from the stair's planes with noise (no renderer needed)."""

from __future__ import annotations

import math

import numpy as np

from hal.types import PointCloudFrame
from pedipush.world.geometry import OrientedBox
from pedipush.world.staircase import Staircase


def staircase(
    yaw: float = 0.2,
    rise: float = 0.18,
    run: float = 0.3,
    width: float = 1.2,
    steps: int = 5,
    origin: tuple[float, float] = (1.5, 0.1),
    walls: tuple[bool, bool] = (False, False),
) -> Staircase:
    return Staircase(
        id=1,
        origin=np.array([origin[0], origin[1], 0.0]),
        yaw=yaw,
        rise_m=rise,
        run_m=run,
        width_m=width,
        steps_seen=steps,
        wall_left=walls[0],
        wall_right=walls[1],
        total_steps=steps,
        top_landing_m=0.8,
    )


def _plane(
    rng: np.random.Generator, n: int, x: tuple[float, float], y: tuple[float, float], z: tuple[float, float]
) -> np.ndarray:
    return np.column_stack([rng.uniform(*x, n), rng.uniform(*y, n), rng.uniform(*z, n)])


def cloud(
    st: Staircase,
    boxes: tuple[OrientedBox, ...] = (),
    noise_m: float = 0.004,
    density: float = 4000.0,
    seed: int = 0,
) -> PointCloudFrame:
    """Points on ground, treads, risers, walls and box faces (odom), noise added, in front of a
    sensor 0.55 m up, 1.3 m before the first riser."""
    rng = np.random.default_rng(seed)
    w = st.width_m / 2
    parts = []
    n = st.total_steps or st.steps_seen

    def add(x: tuple[float, float], y: tuple[float, float], z: tuple[float, float]) -> None:
        area = max(x[1] - x[0], 1e-3) * max(y[1] - y[0], 1e-3) * max(z[1] - z[0], 1e-3)
        area /= min(max(x[1] - x[0], 1e-3), max(y[1] - y[0], 1e-3), max(z[1] - z[0], 1e-3))
        parts.append(_plane(rng, int(area * density), x, y, z))

    add((-1.2, -0.01), (-w - 0.8, w + 0.8), (0, 0))  # ground before the stair
    for side in (-1, 1):
        add(
            (0.0, n * st.run_m + 0.8),
            (side * w + (0.01 if side > 0 else -0.8), side * w + (0.8 if side > 0 else -0.01)),
            (0, 0),
        )
    for i in range(1, n + 1):
        x1 = i * st.run_m + (0.8 if i == n else 0.0)
        add(((i - 1) * st.run_m, x1), (-w, w), (i * st.rise_m, i * st.rise_m))  # tread
        add(((i - 1) * st.run_m, (i - 1) * st.run_m), (-w, w), ((i - 1) * st.rise_m, i * st.rise_m))  # riser
    for wall, side in ((st.wall_left, 1), (st.wall_right, -1)):
        if wall:
            add((0.0, n * st.run_m + 0.8), (side * w, side * w), (0.0, n * st.rise_m + 0.9))
    pts = st.to_odom(np.vstack(parts))
    for b in boxes:
        a, l, h = b.size / 2
        faces = [
            _plane(rng, int(4 * a * l * density), (-a, a), (-l, l), (h, h)),
            _plane(rng, int(4 * l * h * density), (-a, -a), (-l, l), (-h, h)),
            _plane(rng, int(4 * a * h * density), (-a, a), (-l, -l), (-h, h)),
            _plane(rng, int(4 * a * h * density), (-a, a), (l, l), (-h, h)),
        ]
        local = np.vstack(faces)
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        pts = np.vstack([pts, local @ rot.T + b.center])
    pts = pts + rng.normal(0, noise_m, pts.shape)
    sensor = np.eye(4)
    sensor[:3, 3] = st.to_odom([[-1.3, 0.0, 0.55]])[0]
    c, s = math.cos(st.yaw), math.sin(st.yaw)
    sensor[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return PointCloudFrame(0.0, pts, sensor)


def box_on(st: Staircase, step: int, lateral: float, size: tuple[float, float, float]) -> OrientedBox:
    c = st.to_odom([[(step - 0.5) * st.run_m, lateral, step * st.rise_m + size[2] / 2]])[0]
    return OrientedBox(c, np.array(size), st.yaw)
