"""Foot path planning settings (the ``planning`` section of PedipushConfig)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]


class PlanningConfig(BaseModel):
    """Voxel A* / OMPL foot path planning, leg reach and time parameterisation.

    Clearances: the foot is the robot description's foot sphere (``legs.FOOT_RADIUS_M``, a
    kinematic constant, not a setting); free-flight parts of a path keep at
    least ``margin_m`` between the sphere and any geometry. Contact parts (lift-off from the
    rest foothold, the engage segment onto the object face, the push itself, touchdown) may
    touch but never penetrate.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    planner: Literal["astar", "ompl"] = "astar"  # foot path planner: voxel A* (deterministic) or OMPL
    #: A* grid cell (m): fine enough for the 1 cm margin around a 3.6 cm foot
    voxel_m: Annotated[float, Field(ge=0.005, le=0.1)] = 0.02
    margin_m: NonNegFloat = 0.01  # free-flight clearance between the foot sphere and any geometry (m)
    push_height_m: PositiveFloat = 0.07  # foot centre above the tread the object rests on
    push_height_cap_share: Annotated[float, Field(gt=0.0, le=1.0)] = 0.6  # … and at most this share of its height
    #: a push at an object's top edge (after a push whose foot met nothing: a hollow frame's open
    #: side) puts the foot centre this far below the top (m; a frame's top bar is about 2 cm)
    top_push_below_m: PositiveFloat = 0.015
    standoff_m: PositiveFloat = 0.05  # pre-contact gap behind the push start (engage segment)
    lift_m: PositiveFloat = 0.07  # vertical lift-off / touchdown at the rest foothold
    grid_padding_m: NonNegFloat = 0.12  # grid bounds around start, goal and push path
    grid_ceiling_m: PositiveFloat = 0.30  # grid top above the highest of start/goal/object top
    wall_height_m: PositiveFloat = 0.9  # assumed wall height when the world model has walls
    wall_thickness_m: PositiveFloat = 0.05  # assumed wall thickness when the world model has walls (m)
    astar_weight: Annotated[float, Field(ge=1.0, le=5.0)] = 1.0  # 1 = optimal A*
    max_expansions: Annotated[int, Field(ge=100)] = 200_000
    ompl_algorithm: Literal["rrtconnect", "bitstar"] = "rrtconnect"
    # OMPL's budget per search, in state-validity checks (edges are checked state by state at 5 mm):
    # a count, so a seeded search gives the same path on any machine and load (about 0.5 s of one
    # core here at ~60k checks/s; RRT-Connect stops at its first path, BIT* refines until the budget)
    ompl_max_state_checks: Annotated[int, Field(ge=100)] = 30_000
    # an extra wall-clock cap per search (None: none); a cap makes the path depend on the machine's
    # speed and load, so runs that must repeat (lockstep sim, evaluation) leave it unset
    ompl_time_limit_s: PositiveFloat | None = None
    ompl_seed: int | None = 1  # OMPL's RNG is re-seeded with it before every search; None: OMPL's own
    #: cruise speed of the time-parameterised foot paths (m/s; the pedipulation speed)
    foot_speed_m_s: PositiveFloat = 0.15
    foot_accel_m_s2: PositiveFloat = 0.5  # acceleration limit of the foot paths (m/s²)
    sample_dt_s: PositiveFloat = 0.02  # trajectory sample period (the policy rate)
    smoothing_passes: Annotated[int, Field(ge=0, le=5)] = 2  # collision-checked corner cutting
    return_reuses_approach: bool = False  # return = approach reversed when free (one search less)
    # leg reach
    max_push_segment_m: PositiveFloat = 0.30  # lateral foot travel from one stance
    min_reach_margin_rad: NonNegFloat = 0.05  # joint-limit margin every path point must keep
    leg_preference_rad: NonNegFloat = 0.05  # bonus for the leg on the far side of the push
    foot_ahead_m: PositiveFloat = 0.55  # body centre → push contact along the stair axis
    max_inward_m: NonNegFloat = 0.05  # how far the swing foot may cross the body centre line
    #: stance model: False plans every stance level at the height of the front feet's support (the
    #: model all shipped-scene runs use); True poses it on the terrain like Spot stands on stairs
    #: (feet off tread edges, body pitched between front and hind feet) and checks the pushing shin
    #: against the tread noses (see the issue-6 report: in lockstep runs it ended the steep-stairs
    #: stall, but two walled-box-can runs fell approaching the tread-2 box; not yet the default)
    stance_on_terrain: bool = False
    #: the pushing leg's shin may graze a tread nose by this much (m; the stance model's accuracy: in
    #: the sim, shin contact began where it predicted 3-5 mm of clearance); pressing on it is rejected
    shin_graze_m: NonNegFloat = 0.005
