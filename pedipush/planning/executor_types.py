"""The Task Plan Executor's vocabulary: phases, task outcomes, per-task records and transitions."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from pedipush.planning.task_plan import PushTask


class Phase(str, enum.Enum):
    START = "start"
    NEXT_TASK = "next_task"
    PLAN_SEGMENT = "plan_segment"
    ALIGN = "align"
    TRIPOD_ENTER = "tripod_enter"
    APPROACH = "approach"
    PUSH = "push"
    RETREAT = "retreat"
    STAND_DOWN = "stand_down"
    OBSERVE = "observe"
    REOBSERVE = "reobserve"
    EVALUATE = "evaluate"
    CLIMB = "climb"
    DONE = "done"
    FAILED = "failed"


class TaskOutcome(str, enum.Enum):
    CLEARED = "cleared"
    MARKED_STATIC = "marked_static"
    LOST = "lost"
    NOT_CLEARED = "not_cleared"


@dataclass
class TaskRecord:
    """What happened to one task; ``prediction_errors_m`` per push (predicted vs next visual)."""

    task: PushTask
    outcome: TaskOutcome | None = None
    reason: str = ""
    pushes: int = 0
    retries: int = 0
    switched: bool = False  # the planned direction had no foot path; the other one was taken
    carried: tuple[int, ...] = ()  # a chain push: the neighbours pushed off the staircase with it
    extensions: int = 0  # pushes on past the primitive's end when a newer view had more room
    raises: int = 0  # approaches re-planned higher after a leg link caught on the way
    at_top: bool = False  # pushes at the object's top edge after a push whose foot met nothing
    top_tried: bool = False  # … once per task
    prediction_errors_m: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class Transition:
    t_s: float
    source: Phase
    target: Phase
    reason: str
    object_id: int | None
