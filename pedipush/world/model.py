"""WorldModel: the single shared state (staircases, objects, ground) behind a small API."""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from pedipush.world.geometry import FloatArray, OrientedBox
from pedipush.world.objects import (
    Movability,
    MovablePrimitive,
    ObjectStatus,
    TrackedObject,
)
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)

Listener = Callable[[str, TrackedObject], None]


class WorldModel:
    """Staircases {S_i}, objects {O_i} and the ground plane G.

    Readers get immutable snapshots; every change goes through a named method, is logged,
    and is announced to listeners as (event, object). Thread-safe.
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._staircases: dict[int, Staircase] = {}
        self._objects: dict[int, TrackedObject] = {}
        self._ground_z: float | None = None
        self._next_id = 1
        self._listeners: list[Listener] = []

    # ------------------------------------------------------------------ reading
    @property
    def ground_z(self) -> float | None:
        return self._ground_z

    def staircases(self) -> tuple[Staircase, ...]:
        with self._lock:
            return tuple(self._staircases.values())

    def staircase(self, staircase_id: int | None = None) -> Staircase | None:
        """The staircase with ``staircase_id``, or the first one when None."""
        with self._lock:
            if staircase_id is None:
                return next(iter(self._staircases.values()), None)
            return self._staircases.get(staircase_id)

    def objects(self) -> tuple[TrackedObject, ...]:
        with self._lock:
            return tuple(self._objects.values())

    def get(self, object_id: int) -> TrackedObject:
        with self._lock:
            try:
                return self._objects[object_id]
            except KeyError:
                raise KeyError(f"no object with id {object_id}") from None

    def __contains__(self, object_id: int) -> bool:
        return object_id in self._objects

    # ------------------------------------------------------------------ writing
    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def set_ground(self, z: float) -> None:
        self._ground_z = float(z)

    def set_staircase(self, staircase: Staircase) -> None:
        with self._lock:
            self._staircases[staircase.id] = staircase

    def add_object(
        self,
        box: OrientedBox,
        cloud: FloatArray,
        stamp_s: float,
        movability: Movability = Movability.POTENTIALLY_MOVABLE,
        *,
        staircase_id: int | None = None,
        step_index: int | None = None,
        reason: str = "",
    ) -> TrackedObject:
        """Register a new object (a new unique id) and return it."""
        with self._lock:
            obj = TrackedObject(
                id=self._next_id,
                box=box,
                cloud=np.asarray(cloud, dtype=np.float64),
                movability=movability,
                staircase_id=staircase_id,
                step_index=step_index,
                first_seen_s=stamp_s,
                last_seen_s=stamp_s,
                movability_reason=reason,
            )
            self._next_id += 1
            self._objects[obj.id] = obj
        log.info("object %d added (%s) at %s", obj.id, movability.value, np.round(box.center, 3))
        self._emit("added", obj)
        return obj

    def update_object(self, object_id: int, event: str, **changes: Any) -> TrackedObject:
        """Replace fields of an object (``box``, ``cloud``, ``status``, ``predicted_box`` …).

        ``event`` names the change for logs and listeners ("visual_update", "predicted", …).
        """
        with self._lock:
            old = self.get(object_id)
            new = dataclasses.replace(old, **changes)
            self._objects[object_id] = new
        if "status" in changes and changes["status"] is not old.status:
            log.info(
                "object %d status %s → %s %s",
                object_id,
                old.status.value,
                new.status.value,
                new.status_reason,
            )
        self._emit(event, new)
        return new

    def set_primitives(self, object_id: int, primitives: tuple[MovablePrimitive, ...]) -> TrackedObject:
        mov = (
            Movability.STATIC
            if self.get(object_id).movability is Movability.STATIC
            else (Movability.MOVABLE if primitives else Movability.POTENTIALLY_MOVABLE)
        )
        return self.update_object(object_id, "primitives", primitives=tuple(primitives), movability=mov)

    def set_movability(self, object_id: int, movability: Movability, reason: str) -> TrackedObject:
        log.info("object %d movability → %s: %s", object_id, movability.value, reason)
        changes: dict[str, Any] = {"movability": movability, "movability_reason": reason}
        if movability is Movability.STATIC:
            changes["primitives"] = ()
        return self.update_object(object_id, "movability", **changes)

    def set_status(self, object_id: int, status: ObjectStatus, reason: str = "") -> TrackedObject:
        return self.update_object(object_id, "status", status=status, status_reason=reason)

    def remove_object(self, object_id: int, reason: str) -> None:
        with self._lock:
            obj = self._objects.pop(object_id)
        log.info("object %d removed: %s", object_id, reason)
        self._emit("removed", obj)

    def _emit(self, event: str, obj: TrackedObject) -> None:
        for fn in self._listeners:
            fn(event, obj)
