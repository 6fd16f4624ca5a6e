"""A stand-in ``pyzed.sl`` with only the calls ZedCamera uses (the real one needs the ZED SDK + CUDA)."""

from __future__ import annotations

import enum
import sys
import time
import types
from typing import ClassVar

import numpy as np


class ERROR_CODE(enum.Enum):
    SUCCESS = 0
    CAMERA_NOT_DETECTED = 1


class RESOLUTION(enum.Enum):
    HD720 = 0
    HD1080 = 1
    VGA = 2


SHAPES = {RESOLUTION.HD720: (720, 1280), RESOLUTION.HD1080: (1080, 1920), RESOLUTION.VGA: (376, 672)}


class DEPTH_MODE(enum.Enum):
    ULTRA = 0
    NEURAL = 1


class UNIT(enum.Enum):
    METER = 0
    MILLIMETER = 1


class COORDINATE_SYSTEM(enum.Enum):
    IMAGE = 0
    RIGHT_HANDED_Z_UP_X_FWD = 1


class MEASURE(enum.Enum):
    XYZ = 0
    DEPTH = 1


class TIME_REFERENCE(enum.Enum):
    IMAGE = 0
    CURRENT = 1


class InitParameters:
    def __init__(self) -> None:
        self.camera_resolution = RESOLUTION.VGA
        self.camera_fps = 15
        self.depth_mode = DEPTH_MODE.NEURAL
        self.coordinate_units = UNIT.MILLIMETER
        self.coordinate_system = COORDINATE_SYSTEM.IMAGE
        self.depth_minimum_distance = 0.0


class RuntimeParameters:
    pass


class Mat:
    def __init__(self) -> None:
        self._data = np.zeros((1, 1, 4), dtype=np.float32)

    def get_data(self) -> np.ndarray:
        return self._data


class Timestamp:
    def __init__(self, ns: int) -> None:
        self._ns = ns

    def get_nanoseconds(self) -> int:
        return self._ns


class Camera:
    """Sees a wall ``WALL_X`` m ahead (in its x-forward frame); a quarter of the pixels are invalid."""

    WALL_X = 1.5
    instances: ClassVar[list[Camera]] = []
    image_age_s = 0.01
    fail_open = False

    def __init__(self) -> None:
        self.init: InitParameters | None = None
        self.measures: list[MEASURE] = []
        self.closed = False
        Camera.instances.append(self)

    def open(self, init: InitParameters) -> ERROR_CODE:
        self.init = init
        return ERROR_CODE.CAMERA_NOT_DETECTED if Camera.fail_open else ERROR_CODE.SUCCESS

    def grab(self, runtime: RuntimeParameters) -> ERROR_CODE:
        self._t_ns = int((time.time() - Camera.image_age_s) * 1e9)
        return ERROR_CODE.SUCCESS

    def retrieve_measure(self, mat: Mat, measure: MEASURE) -> ERROR_CODE:
        assert self.init is not None
        self.measures.append(measure)
        h, w = SHAPES[self.init.camera_resolution]
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        scale = 1.0 if self.init.coordinate_units is UNIT.METER else 1000.0
        x = np.full((h, w), self.WALL_X, dtype=np.float32)
        y = (w / 2 - u) / 530.0 * self.WALL_X
        z = (h / 2 - v) / 530.0 * self.WALL_X
        data = np.stack([x, y, z, np.zeros_like(x)], axis=-1) * scale
        data[::2, ::2, :3] = np.nan  # holes
        data[1::4, 1::4, 0] = np.inf  # occlusions
        mat._data = data
        return ERROR_CODE.SUCCESS

    def get_timestamp(self, ref: TIME_REFERENCE) -> Timestamp:
        return Timestamp(self._t_ns)

    def close(self) -> None:
        self.closed = True


def install() -> types.ModuleType:
    """Put this module in sys.modules as ``pyzed.sl`` (and a ``pyzed`` package holding it)."""
    pkg = types.ModuleType("pyzed")
    sl = sys.modules[__name__]
    pkg.sl = sl  # type: ignore[attr-defined]
    sys.modules["pyzed"] = pkg
    sys.modules["pyzed.sl"] = sl
    return sl
