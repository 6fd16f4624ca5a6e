"""Collision geometry for the swing foot: the world model as yaw-locked solid boxes + exact SDF."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedipush.world import OrientedBox, Staircase
from pedipush.world.geometry import FloatArray

GROUND_LABEL = "ground"
#: the ground is a slab this large (m; x, y, thickness) whose top is the ground height
GROUND_SLAB_M = (100.0, 100.0, 1.0)
#: straight foot motions are checked at samples this far apart (m)
SEGMENT_STEP_M = 0.005


@dataclass(frozen=True)
class Solid:
    """One yaw-locked solid box of the collision world, with a label for reasons and filters."""

    label: str  # "ground", "step3", "wall_left", "object7" …
    box: OrientedBox


def object_label(object_id: int) -> str:
    return f"object{object_id}"


def ground_solid(x: float, y: float, z: float, yaw: float) -> Solid:
    """The ground as a solid slab whose top is at height ``z`` (centred below (x, y))."""
    return Solid(GROUND_LABEL, OrientedBox(np.array([x, y, z - GROUND_SLAB_M[2] / 2]), np.array(GROUND_SLAB_M), yaw))


def staircase_solids(
    stairs: Staircase, ground_z: float | None = None, *, wall_height_m: float, wall_thickness_m: float
) -> list[Solid]:
    """Ground, one solid block per step (ground up to its tread, closed risers) and walls.

    Steps beyond the seen ones are unknown and left out; the top step continues into the
    landing when its depth is known.
    """
    z0 = float(stairs.origin[2]) if ground_z is None else float(ground_z)
    out = [ground_solid(float(stairs.origin[0]), float(stairs.origin[1]), z0, stairs.yaw)]
    n = stairs.total_steps if stairs.total_steps is not None else stairs.steps_seen
    landing = stairs.top_landing_m if math.isfinite(stairs.top_landing_m) else 0.0
    for i in range(1, n + 1):
        y_lo, y_hi = stairs.lateral_extent(i)
        x_lo, x_hi = (i - 1) * stairs.run_m, i * stairs.run_m + (landing if i == n else 0.0)
        top = stairs.tread_height(i)
        c = stairs.to_odom([[(x_lo + x_hi) / 2, (y_lo + y_hi) / 2, 0.0]])[0]
        c[2] = (z0 + top) / 2
        out.append(Solid(f"step{i}", OrientedBox(c, np.array([x_hi - x_lo, y_hi - y_lo, top - z0]), stairs.yaw)))
    length = n * stairs.run_m + landing
    top_z = stairs.tread_height(n) + wall_height_m
    half = stairs.width_m / 2
    for name, present, y in (
        ("wall_left", stairs.wall_left, half + wall_thickness_m / 2),
        ("wall_right", stairs.wall_right, -half - wall_thickness_m / 2),
    ):
        if present:
            c = stairs.to_odom([[length / 2, stairs.y_center_m + y, 0.0]])[0]
            c[2] = (z0 + top_z) / 2
            out.append(Solid(name, OrientedBox(c, np.array([length, wall_thickness_m, top_z - z0]), stairs.yaw)))
    return out


class CollisionChecker:
    """Distance queries for the foot centre against a set of solids (shared by both planners).

    A foot centre ``p`` is free at clearance ``c`` when every solid is at least
    ``foot_radius_m + c`` away: c = 0 means touching is allowed, penetration is not.
    """

    def __init__(self, solids: list[Solid], foot_radius_m: float) -> None:
        self.solids = tuple(solids)
        self.foot_radius_m = float(foot_radius_m)
        self._c = np.array([s.box.center for s in solids]).reshape(-1, 3)
        self._h = np.array([s.box.size / 2 for s in solids]).reshape(-1, 3)
        yaw = np.array([s.box.yaw for s in solids])
        self._cos, self._sin = np.cos(yaw), np.sin(yaw)
        self._rows = [
            (float(cc[0]), float(cc[1]), float(cc[2]), float(h[0]), float(h[1]), float(h[2]), float(co), float(si))
            for cc, h, co, si in zip(self._c, self._h, self._cos, self._sin, strict=True)
        ]

    @classmethod
    def from_world(
        cls,
        stairs: Staircase | None,
        boxes: dict[int, OrientedBox],
        foot_radius_m: float,
        ground_z: float | None = None,
        *,
        wall_height_m: float,
        wall_thickness_m: float,
    ) -> CollisionChecker:
        solids: list[Solid] = []
        if stairs is not None:
            solids += staircase_solids(stairs, ground_z, wall_height_m=wall_height_m, wall_thickness_m=wall_thickness_m)
        elif ground_z is not None:
            solids.append(ground_solid(0.0, 0.0, ground_z, 0.0))
        solids += [Solid(object_label(i), b) for i, b in sorted(boxes.items())]
        return cls(solids, foot_radius_m)

    # ------------------------------------------------------------------ variants
    def without(self, *labels: str) -> CollisionChecker:
        return CollisionChecker([s for s in self.solids if s.label not in labels], self.foot_radius_m)

    def with_solid(self, label: str, box: OrientedBox) -> CollisionChecker:
        """Replace (or add) the solid called ``label``."""
        return CollisionChecker([s for s in self.solids if s.label != label] + [Solid(label, box)], self.foot_radius_m)

    # ------------------------------------------------------------------ queries
    def distances(self, points: npt.ArrayLike) -> FloatArray:
        """Signed distance (N, M) of each foot centre to each solid's surface."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if not self.solids:
            return np.full((len(p), 0), np.inf)
        d = p[:, None, :] - self._c[None]
        q = np.empty_like(d)
        q[..., 0] = np.abs(self._cos * d[..., 0] + self._sin * d[..., 1])
        q[..., 1] = np.abs(-self._sin * d[..., 0] + self._cos * d[..., 1])
        q[..., 2] = np.abs(d[..., 2])
        q -= self._h
        outside = np.sqrt(np.square(np.maximum(q, 0.0)).sum(axis=2))
        return np.asarray(outside + np.minimum(q.max(axis=2), 0.0))

    def aabb(self) -> tuple[FloatArray, FloatArray]:
        """Axis-aligned bounds (M, 3) lo / hi of each solid in odom."""
        ext = np.column_stack(
            [
                np.abs(self._cos) * self._h[:, 0] + np.abs(self._sin) * self._h[:, 1],
                np.abs(self._sin) * self._h[:, 0] + np.abs(self._cos) * self._h[:, 1],
                self._h[:, 2],
            ]
        )
        return self._c - ext, self._c + ext

    def near(self, lo: FloatArray, hi: FloatArray, pad_m: float) -> CollisionChecker:
        """The solids whose bounds come within ``pad_m`` of the region [lo, hi]."""
        blo, bhi = self.aabb()
        keep = np.flatnonzero(((blo <= hi + pad_m) & (bhi >= lo - pad_m)).all(axis=1))
        return CollisionChecker([self.solids[int(k)] for k in keep], self.foot_radius_m)

    def clearance(self, points: npt.ArrayLike) -> FloatArray:
        """Foot-sphere clearance (N,) to the nearest solid (negative: penetrating)."""
        d = self.distances(points)
        if d.shape[1] == 0:
            return np.full(d.shape[0], np.inf)
        return np.asarray(d.min(axis=1) - self.foot_radius_m)

    def clearance_point(self, x: float, y: float, z: float) -> float:
        """Scalar twin of :meth:`clearance` for one point (pure Python, for sampling planners)."""
        best = math.inf
        for cx, cy, cz, hx, hy, hz, co, si in self._rows:
            dx, dy = x - cx, y - cy
            qx = abs(co * dx + si * dy) - hx
            qy = abs(-si * dx + co * dy) - hy
            qz = abs(z - cz) - hz
            ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
            d = math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, qy, qz), 0.0)
            if d < best:
                best = d
        return best - self.foot_radius_m

    def nearest(self, point: npt.ArrayLike) -> tuple[str, float]:
        """(label, clearance) of the solid nearest to one foot centre."""
        d = self.distances(point)[0]
        k = int(np.argmin(d))
        return self.solids[k].label, float(d[k] - self.foot_radius_m)

    def is_free(self, point: npt.ArrayLike, clearance_m: float = 0.0) -> bool:
        return bool(self.clearance(point)[0] >= clearance_m)

    def segment_free(
        self, a: npt.ArrayLike, b: npt.ArrayLike, clearance_m: float = 0.0, step_m: float = SEGMENT_STEP_M
    ) -> bool:
        """True when the straight foot motion a → b keeps ``clearance_m`` everywhere.

        Samples every ``step_m`` and demands ``step_m / 2`` extra clearance at the samples, so
        (the distance field being 1-Lipschitz) the continuous segment is certified.
        """
        pts = sample_segment(np.asarray(a, float), np.asarray(b, float), step_m)
        return bool((self.clearance(pts) >= clearance_m + step_m / 2).all())

    def path_free(self, path: FloatArray, clearance_m: float = 0.0, step_m: float = SEGMENT_STEP_M) -> bool:
        pts = sample_polyline(path, step_m)
        return bool((self.clearance(pts) >= clearance_m + step_m / 2).all())


def sample_segment(a: FloatArray, b: FloatArray, step_m: float) -> FloatArray:
    n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step_m))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return np.asarray(a + t * (b - a))


def sample_polyline(path: FloatArray, step_m: float) -> FloatArray:
    """Points along a polyline (K, 3) no farther than ``step_m`` apart (vertices included)."""
    path = np.atleast_2d(np.asarray(path, dtype=np.float64))
    if len(path) == 1:
        return path.copy()
    seg = np.diff(path, axis=0)
    n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / step_m).astype(np.int64))
    k = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([path[k] + t[:, None] * seg[k], path[-1:]])
