"""Run recorder: event log, world-model snapshot PNGs, a rerun (.rrd) recording, summary.json."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from hal.types import PointCloudFrame, RobotState
from pedipush.world.geometry import FloatArray, OrientedBox
from pedipush.world.model import WorldModel
from pedipush.world.objects import Movability

log = logging.getLogger(__name__)


def json_default(o: Any) -> Any:
    """``json.dumps(default=...)`` for numpy arrays and scalars, paths and enums."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if hasattr(o, "value"):
        return o.value
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


class Recorder:
    """Writes one run to ``out_dir``; every method is cheap enough for the executor tick.

    Files: ``events.jsonl`` (one JSON object a line, flushed as written), ``snapshots/*.png``,
    ``run.rrd`` (rerun-sdk; open with ``rerun run.rrd``) and ``summary.json`` (``finish``).
    """

    def __init__(self, out_dir: Path, rerun: bool = True, cloud_every_s: float = 0.5) -> None:
        self.out_dir = Path(out_dir)
        (self.out_dir / "snapshots").mkdir(parents=True, exist_ok=True)
        self._events = (self.out_dir / "events.jsonl").open("w")
        self._snap_count = 0
        self._cloud_every_s = cloud_every_s
        self._last_cloud_s = -math.inf
        self._rr: Any = None
        if rerun:
            import rerun as rr

            self._rr = rr.RecordingStream("pedipush")
            self._rr.save(str(self.out_dir / "run.rrd"))
            self._rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # ------------------------------------------------------------------ events
    def event(self, t_s: float, kind: str, **data: Any) -> None:
        self._events.write(json.dumps({"t_s": round(t_s, 4), "kind": kind, **data}, default=json_default) + "\n")
        self._events.flush()

    # ------------------------------------------------------------------ rerun
    def _time(self, t_s: float) -> None:
        self._rr.set_time("sim_time", duration=float(t_s))

    def log_robot(self, state: RobotState) -> None:
        if self._rr is None:
            return
        import rerun as rr

        self._time(state.stamp_s)
        w, x, y, z = state.body.quaternion
        self._rr.log(
            "world/robot",
            rr.Transform3D(translation=state.body.position, quaternion=rr.Quaternion(xyzw=[x, y, z, w])),
        )

    def log_cloud(self, frame: PointCloudFrame) -> None:
        if self._rr is None or frame.stamp_s - self._last_cloud_s < self._cloud_every_s:
            return
        import rerun as rr

        self._last_cloud_s = frame.stamp_s
        self._time(frame.stamp_s)
        pts = frame.points[:: max(1, len(frame) // 20000)]
        self._rr.log("world/cloud", rr.Points3D(pts, radii=0.005, colors=_height_colors(pts[:, 2])))

    def log_world(self, t_s: float, world: WorldModel) -> None:
        if self._rr is None:
            return
        import rerun as rr

        self._time(t_s)
        objs = world.objects()
        if not objs:
            return
        boxes = [o.predicted_box or o.box for o in objs]
        self._rr.log(
            "world/objects",
            rr.Boxes3D(
                centers=[b.center for b in boxes],
                half_sizes=[b.size / 2 for b in boxes],
                rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 0, 1], radians=b.yaw) for b in boxes],
                colors=[(220, 40, 40) if o.movability is Movability.STATIC else (40, 180, 60) for o in objs],
                labels=[f"#{o.id} {o.status.value}" for o in objs],
            ),
        )

    def log_foot_path(self, t_s: float, points: FloatArray) -> None:
        if self._rr is None:
            return
        import rerun as rr

        self._time(t_s)
        self._rr.log("world/foot_path", rr.LineStrips3D([points], colors=[(230, 0, 230)]))

    # ------------------------------------------------------------------ snapshots
    def snapshot(
        self,
        name: str,
        world: WorldModel,
        initial: dict[int, OrientedBox] | None = None,
        foot_path: FloatArray | None = None,
        title: str = "",
    ) -> Path:
        """Top and side view of the world model, drawn like the paper's figures."""
        from pedipush.runtime.drawing import draw_world

        self._snap_count += 1
        path = self.out_dir / "snapshots" / f"{self._snap_count:03d}_{name}.png"
        draw_world(path, world, initial=initial or {}, foot_path=foot_path, title=title or name)
        return path

    # ------------------------------------------------------------------ end
    def finish(self, summary: dict[str, Any]) -> Path:
        path = self.out_dir / "summary.json"
        path.write_text(json.dumps(summary, indent=2, default=json_default) + "\n")
        self._events.close()
        if self._rr is not None:
            self._rr.flush()
            self._rr = None
        return path


def _height_colors(z: FloatArray) -> FloatArray:
    lo, hi = float(np.percentile(z, 2)), float(np.percentile(z, 98))
    t = np.clip((z - lo) / max(hi - lo, 1e-6), 0, 1)
    return (np.column_stack([t, 0.3 + 0.4 * (1 - np.abs(t - 0.5) * 2), 1 - t]) * 255).astype(np.uint8)
