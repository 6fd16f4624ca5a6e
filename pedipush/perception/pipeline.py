"""Perception entry point: one gravity-aligned odom frame → staircase, labels, clusters, primitives."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hal.types import PointCloudFrame
from pedipush.perception.cloud import bottom_slope, normals, veil_mask, voxel_down
from pedipush.perception.clutter import Cluster, ClutterStats, segment_clutter
from pedipush.perception.primitives import movable_primitives
from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.detect import detect_staircase
from pedipush.perception.stairs.filter import StaircaseEstimator
from pedipush.perception.stairs.labels import LabelArray, PointLabel, label_columns
from pedipush.perception.stairs.measurement import StairMeasurement
from pedipush.perception.stats import histogram_peaks
from pedipush.world.geometry import FloatArray
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)

#: fewer valid points than this in a frame (or below the sensor, for the ground) hold nothing
MIN_VALID_POINTS = 50
#: the ground: the lowest height-histogram peak (1 cm bins, peaks 5 cm apart) holding at least
#: GROUND_MIN_SHARE of the points and GROUND_MIN_COUNT, at least GROUND_BELOW_SENSOR_M below the
#: sensor; its height is the median of the points within GROUND_BAND_M of it (m)
GROUND_BIN_M = 0.01
GROUND_MIN_SEP_M = 0.05
GROUND_MIN_SHARE = 0.02
GROUND_MIN_COUNT = 30
GROUND_BELOW_SENSOR_M = 0.2
GROUND_BAND_M = 0.02
#: beyond FAR_GROUND_M the ground band grows with GROUND_NOISE_SIGMAS σ of the depth noise along
#: the ray, for points within FAR_GROUND_CAP_M of the ground (below the lowest rise) (m)
FAR_GROUND_M = 2.5
FAR_GROUND_CAP_M = 0.06
GROUND_NOISE_SIGMAS = 2.5
#: normals of the stair cloud from this many neighbours (open3d hybrid search)
STAIR_NORMAL_NN = 10
#: the image's bottom border is estimated from every this-many-th valid point
BOTTOM_SLOPE_STRIDE = 16


@dataclass(frozen=True)
class PerceptionResult:
    """Everything one frame produced (clusters are per frame; tracking associates them)."""

    stamp_s: float
    staircase: Staircase | None  # the fused estimate after this frame
    measurement: StairMeasurement | None  # this frame's own staircase fit
    labels: LabelArray  # (N,) PointLabel per input point
    clusters: tuple[Cluster, ...]
    ground_z: float | None
    timing_ms: dict[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    stats: ClutterStats = field(default_factory=ClutterStats)

    @property
    def ok(self) -> bool:
        return self.staircase is not None


def ground_level(z: FloatArray, sensor_z: float | None) -> float | None:
    """Lowest height-histogram peak holding ≥ 2 % of the points (below the sensor)."""
    if len(z) < MIN_VALID_POINTS:
        return None
    zz = z if sensor_z is None else z[z < sensor_z - GROUND_BELOW_SENSOR_M]
    min_count = max(GROUND_MIN_SHARE * len(z), GROUND_MIN_COUNT)
    peaks = histogram_peaks(zz, GROUND_BIN_M, min_count, GROUND_MIN_SEP_M) if len(zz) else []
    if not peaks:
        return None
    g = min(peaks)
    band = np.abs(zz - g) < GROUND_BAND_M
    return float(np.median(zz[band]))


class Perception:
    """Staircase estimation, ground segmentation, clutter clusters and movable primitives."""

    def __init__(self, cfg: PerceptionConfig | None = None) -> None:
        self.cfg = cfg or PerceptionConfig()
        self.estimator = StaircaseEstimator(self.cfg)
        self._since_detection = 0  # frames since the staircase was last fitted

    def reset(self) -> None:
        self.estimator.reset()
        self._since_detection = 0

    def _empty(self, frame: PointCloudFrame | None, why: str, t0: float) -> PerceptionResult:
        log.warning("perception: %s", why)
        n = len(frame) if frame is not None else 0
        return PerceptionResult(
            stamp_s=frame.stamp_s if frame is not None else math.nan,
            staircase=self.estimator.staircase(),
            measurement=None,
            labels=np.full(n, PointLabel.INVALID, dtype=np.int8),
            clusters=(),
            ground_z=self.estimator.ground_z,
            timing_ms={"total": 1e3 * (time.perf_counter() - t0)},
            warnings=(why,),
        )

    def process(
        self, frame: PointCloudFrame, robot_points: npt.ArrayLike | None = None, ground_z: float | None = None
    ) -> PerceptionResult:
        """Run the whole perception cycle on one frame.

        ``robot_points``: the robot's links as (K, 3) points or (K, 2, 3) segments in odom
        (e.g. hips, knees and feet from the rigid-body model), so its legs never become
        objects. ``ground_z``: the ground height when the caller knows it (else estimated).
        Bad input (empty, all-NaN, no staircase) gives a result with a warning, never raises.
        """
        cfg = self.cfg
        t0 = time.perf_counter()
        pts_all = np.asarray(frame.points, dtype=np.float64)
        if pts_all.ndim != 2 or pts_all.shape[1] != 3 or len(pts_all) == 0:
            return self._empty(frame, f"empty or malformed cloud {pts_all.shape}", t0)
        pose = np.asarray(frame.sensor_pose, dtype=np.float64)
        pose_ok = pose.shape == (4, 4) and bool(np.isfinite(pose).all())
        sensor = pose[:3, 3] if pose_ok else None
        warnings: list[str] = []
        if frame.frame != "odom":
            warnings.append(f"cloud frame is {frame.frame!r}, expected 'odom'")
        # one float32 column copy (x, y, z rows) feeds the range filter, the ground band and the
        # labeller; float64 rows are gathered only where open3d or the box fits need them
        cols = np.array(pts_all.T, dtype=np.float32, order="C")
        dcols: npt.NDArray[np.float32] | None = None
        rng: npt.NDArray[np.float32] | None = None
        if sensor is not None:
            dcols = cols - sensor.astype(np.float32)[:, None]
            d2 = dcols[0] * dcols[0] + dcols[1] * dcols[1] + dcols[2] * dcols[2]  # NaN compares False
            idx = np.flatnonzero((d2 >= cfg.min_range_m**2) & (d2 <= cfg.max_range_m**2))
        else:
            idx = np.flatnonzero(np.isfinite(cols).all(axis=0))
        if len(idx) < MIN_VALID_POINTS:
            return self._empty(frame, f"only {len(idx)} valid points", t0)
        if len(idx) < len(pts_all):
            cols = np.take(cols, idx, axis=1)  # (np.take: several times faster than a[:, idx])
            if dcols is not None:
                dcols, d2 = np.take(dcols, idx, axis=1), d2[idx]
        if dcols is not None:
            rng = np.sqrt(d2)
        timing: dict[str, float] = {}
        t = time.perf_counter()
        gz = ground_z if ground_z is not None else self.estimator.ground_z
        if gz is None:
            gz = ground_level(cols[2].astype(np.float64), None if sensor is None else float(sensor[2]))
        if gz is None:
            not_ground = np.ones(len(idx), bool)
        elif dcols is not None and rng is not None:
            # far ground is noisy (σ ≈ coeff·d² along the ray): beyond 2.5 m the band grows as
            # the ground label's does, capped below the lowest rise (a yawed camera sees much
            # far ground; left in, it out-votes the treads in the climb-direction test)
            dz = np.abs(cols[2] - np.float32(gz))
            not_ground = dz > GROUND_BAND_M
            far = np.flatnonzero(not_ground & (d2 > FAR_GROUND_M**2) & (dz < FAR_GROUND_CAP_M))
            kd = GROUND_NOISE_SIGMAS * cfg.depth_noise_coeff * rng[far]
            not_ground[far] = dz[far] > GROUND_BAND_M + kd * np.abs(dcols[2, far])
        else:
            not_ground = np.abs(cols[2] - np.float32(gz)) > GROUND_BAND_M
        # the staircase is fitted every frame until an estimate stands, then every
        # ``stair_detect_every``-th frame (in between, the fused estimate labels the frame)
        prior = self.estimator.prior()
        detect = prior is None or self._since_detection + 1 >= cfg.stair_detect_every
        meas: StairMeasurement | None = None
        if detect:
            ds = voxel_down(np.take(pts_all, idx[not_ground], axis=0), cfg.stair_voxel_m)
            nrm = normals(ds, cfg.normal_radius_m, max_nn=STAIR_NORMAL_NN, viewpoint=sensor)
        timing["preprocess"] = 1e3 * (time.perf_counter() - t)
        t = time.perf_counter()
        if detect:
            self._since_detection = 0
            bottom = bottom_slope(pts_all[idx[::BOTTOM_SLOPE_STRIDE]], pose, stride=1) if pose_ok else None
            meas = detect_staircase(ds, nrm, pose if pose_ok else None, cfg, prior, gz, bottom)
            stair = self.estimator.update(meas) if meas is not None else self.estimator.staircase()
            if meas is None:
                warnings.append("no staircase in this frame" + (" (keeping the previous estimate)" if stair else ""))
        else:
            self._since_detection += 1
            stair = self.estimator.staircase()
        if gz is None and meas is not None:
            gz = meas.ground_z
        labels = np.full(len(pts_all), PointLabel.INVALID, dtype=np.int8)
        lab_valid = label_columns(cols, dcols, rng, stair, gz, cfg)
        labels[idx] = lab_valid
        timing["stairs"] = 1e3 * (time.perf_counter() - t)
        t = time.perf_counter()
        sel = np.flatnonzero(lab_valid == PointLabel.OTHER)
        if cfg.veil_filter and dcols is not None and rng is not None and len(sel):
            veil = veil_mask(
                dcols,
                rng,
                sel,
                pose[:3, :3],
                cfg.veil_cell,
                cfg.veil_row,
                cfg.veil_min_gap_m,
                cfg.depth_noise_coeff,
                cfg.veil_noise_sigmas,
                math.radians(cfg.camera_hfov_deg),
            )
            sel = sel[~veil]
        other = np.take(pts_all, idx[sel], axis=0)
        clusters, stats = segment_clutter(
            other,
            stair,
            gz if gz is not None else 0.0,
            robot_points,
            cfg,
            None if sensor is None else float(sensor[2]),
        )
        timing["clutter"] = 1e3 * (time.perf_counter() - t)
        t = time.perf_counter()
        if stair is not None:
            boxes = [c.box for c in clusters]
            done = []
            for i, c in enumerate(clusters):
                if not c.static:
                    others = boxes[:i] + boxes[i + 1 :]
                    prims = movable_primitives(c.box, stair, c.step_index, others, cfg, sensor)
                    c = Cluster(c.points, c.box, c.step_index, c.static, c.reason, prims)
                done.append(c)
            clusters = done
        timing["primitives"] = 1e3 * (time.perf_counter() - t)
        timing["total"] = 1e3 * (time.perf_counter() - t0)
        for w in warnings:
            log.warning("perception: %s", w)
        return PerceptionResult(
            stamp_s=frame.stamp_s,
            staircase=stair,
            measurement=meas,
            labels=labels,
            clusters=tuple(clusters),
            ground_z=gz,
            timing_ms=timing,
            warnings=tuple(warnings),
            stats=stats,
        )
