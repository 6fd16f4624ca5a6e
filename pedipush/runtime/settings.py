"""Realtime-runtime settings (the ``runtime.realtime`` section): perception worker and recorder process."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

StartMethod = Literal["spawn", "forkserver"]


class RealtimeSettings(BaseModel):
    """Where the heavy, GIL-holding work runs in ``runtime.mode=realtime`` (lockstep ignores it).

    ``perception_worker``: perception (open3d) runs in a child process, fed the latest frame
    over shared memory; the session's perception task never waits for it. ``recorder_process``:
    snapshot PNGs (matplotlib) and the rerun recording are written by a child process.
    Children are started with ``start_method`` (never ``fork``: the parent has threads and
    MuJoCo/open3d loaded) and run ``nice``-d so the robot threads win the CPU.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: scheduling of the robot-side threads (control loop; the realtime sim's physics): SCHED_FIFO
    #: keeps the 250 Hz loop on time on a loaded machine; needs CAP_SYS_NICE, else a warning and
    #: normal scheduling ("other": never try)
    robot_sched: Literal["fifo", "rr", "other"] = "fifo"
    robot_priority: Annotated[int, Field(ge=1, le=99)] = 20
    #: the executor (main) and perception threads' policy, at ``executor_priority``. Default
    #: "other": the executor plans in CPU bursts of 1-2 s (stance choice, foot paths), and at a
    #: real-time priority such a burst starves every normal thread of the process (the Spot
    #: driver's streams and gRPC's own threads: joint commands went unacknowledged for 500 ms in
    #: the HIL runs). "fifo" avoids a priority inversion on a machine loaded by other work (a
    #: descheduled GIL holder; 35 ms policy ticks measured under load 11) at that cost.
    executor_sched: Literal["fifo", "rr", "other"] = "other"
    executor_priority: Annotated[int, Field(ge=1, le=99)] = 10
    perception_worker: bool = True
    recorder_process: bool = True
    #: the realtime sim's camera casts its rays in a child process (sim backend only)
    sim_camera_process: bool = True
    start_method: StartMethod = "spawn"
    worker_nice: Annotated[int, Field(ge=0, le=19)] = 5
    recorder_nice: Annotated[int, Field(ge=0, le=19)] = 10
    sim_camera_nice: Annotated[int, Field(ge=0, le=19)] = 5
    #: the worker must report ready (imports, open3d) within this; the run ends with the reason if not
    worker_start_timeout_s: Annotated[float, Field(gt=0)] = 120.0
    #: a frame in flight for longer than this means the worker hangs: the run ends with the reason
    worker_reply_timeout_s: Annotated[float, Field(gt=0)] = 10.0
    #: recorder messages in flight; stream logs (clouds, boxes) beyond it are dropped and counted,
    #: snapshots and foot paths never are (they wait in an in-process backlog)
    recorder_queue: Annotated[int, Field(ge=4)] = 256
    #: the recorder process gets this long to write what is queued at the end of the run
    recorder_drain_timeout_s: Annotated[float, Field(gt=0)] = 120.0
