"""Names of MJCF entities, kept in one place; ids are resolved once from these."""

from __future__ import annotations

from hal.types import JOINT_NAMES, LEG_NAMES

ROBOT_ROOT_BODY = "body"  # the floating base (free joint ROOT_JOINT)
ROOT_JOINT = "root"
CAMERA_SITE = "zed_camera"  # site on the body at the scene's camera mount (x fwd, y left, z up)

#: MJCF joint / actuator name for each hal joint: "fl.hx" → "fl_hx".
JOINTS: tuple[str, ...] = tuple(n.replace(".", "_") for n in JOINT_NAMES)
ACTUATORS: tuple[str, ...] = JOINTS
HIP_BODIES: tuple[str, ...] = tuple(f"{leg}_hip" for leg in LEG_NAMES)
UPPER_LEG_BODIES: tuple[str, ...] = tuple(f"{leg}_uleg" for leg in LEG_NAMES)
LOWER_LEG_BODIES: tuple[str, ...] = tuple(f"{leg}_lleg" for leg in LEG_NAMES)
FOOT_GEOMS: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES)
FOOT_SITES: tuple[str, ...] = tuple(f"{leg}_foot_site" for leg in LEG_NAMES)  # foot sphere centre

GROUND_GEOM = "ground"
STAIR_PREFIX = "stair_"  # stair_riser_<i>, stair_tread_<i>, stair_landing, stair_wall_left/right


def object_body(index: int) -> str:
    """Body name of scene object ``index`` (0-based, the scene file's order)."""
    return f"object_{index}"
