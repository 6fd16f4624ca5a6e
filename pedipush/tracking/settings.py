"""Tracking settings (the ``tracking`` section of PedipushConfig)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, le=1)]


class TrackingConfig(BaseModel):
    """Association, ICP, prediction, object filter and failure-mode thresholds."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: object displacement during a push: proprioceptive (the method) or open-loop (baseline)
    predictor: Literal["proprioceptive", "open_loop"] = "proprioceptive"

    # visual data association (primary: IoU against the target box)
    iou_threshold: Annotated[float, Field(gt=0, le=1)] = 0.2  # a detection matches a target box with at least this IoU
    # a partial view inside a fuller box (or the reverse): intersection over the smaller box
    containment_threshold: Annotated[float, Field(gt=0, le=1)] | None = 0.6  # None: no containment matches
    containment_margin_m: NonNeg = 0.02  # both boxes grown by this for the containment test
    #: a target and a detection both still unmatched whose footprints overlap by this share of the
    #: smaller one are one object (objects never interpenetrate); None: no such matches
    overlap_threshold: Annotated[float, Field(gt=0, le=1)] | None = 0.3
    # fallback gate (objects with a pending prediction only): squared Mahalanobis distance of
    # the detection centre under the object filter, and the allowed box volume ratio
    gate_enabled: bool = True  # False: IoU only, as in the method (e.g. for the baseline)
    gate_chi2: Pos = 9.21  # 99 % for 2 dof
    #: the gated detection's box volume within this ratio of the object's
    gate_min_volume_ratio: Annotated[float, Field(gt=0, le=1)] = 0.4

    # ICP merge of a matched cluster into the object's cloud (open3d)
    icp_method: Literal["point_to_plane", "point_to_point"] = "point_to_plane"  # open3d ICP variant
    icp_voxel_m: Pos = 0.02  # both clouds are downsampled to this for registration
    icp_max_correspondence_m: Pos = 0.03  # ICP correspondences within this (m)
    icp_robust_k_m: Pos = 0.01  # Tukey kernel width (point-to-plane)
    icp_max_iterations: Annotated[int, Field(ge=1, le=200)] = 30  # ICP iterations at most
    icp_min_fitness: Fraction = 0.5  # a merge needs this share of the new view's points matched
    icp_max_rmse_m: Pos = 0.015  # and an inlier RMSE below this (m)
    icp_min_constraint: Fraction = 0.05  # share of normals a correction direction needs
    cloud_voxel_m: Pos = 0.01  # the merged cloud's voxel cap
    cloud_replace_m: Pos = 0.02  # old points within a voxel of the new view are replaced
    cloud_max_points: Annotated[int, Field(ge=100)] = 4000  # the merged cloud is capped at this many points

    # proprioceptive prediction: foot centre to the contact face (the foot sphere radius)
    foot_contact_offset_m: NonNeg = 0.036  # foot centre to the contact face (m): the foot sphere radius

    # object filter (constant position, predicted displacement as control input)
    filter_measurement_sigma_m: Pos = 0.02  # visual measurement σ of the object centre (m)
    filter_idle_sigma_m: NonNeg = 0.002  # process noise per perception cycle
    filter_push_sigma_per_m: NonNeg = 0.3  # process noise per metre of predicted displacement
    filter_open_loop_sigma_m: NonNeg = 0.15  # extra sigma for a push predicted without contact
    filter_initial_sigma_m: Pos = 0.03  # a new object's centre σ (m)

    # failure modes
    #: an object expected in view and not detected for this many frames is lost
    lost_after_frames: Annotated[int, Field(ge=1)] = 5
    #: … and one seen in fewer frames than this before (never pushed) was a phantom (a fragment of
    #: a frame's bars, a wall remnant): it is removed from the world model, not kept as a lost
    #: obstacle (development seeds: two such lost pieces left a frame no stance)
    confirm_frames: Annotated[int, Field(ge=1)] = 3
    edge_tolerance_m: NonNeg = 0.05  # "pushed to the open edge" within this of the end
    camera_min_range_m: NonNeg = 0.3  # the camera sees a box from this range (m)
    camera_max_range_m: Pos = 4.0  # up to this range (m): the perception range
    view_margin_deg: NonNeg = 3.0  # a box must be this far inside the image edges
    reobserve_standoff_m: tuple[Pos, Pos] = (0.8, 2.4)  # re-observation poses this far from the object (min, max; m)
    #: and up to this far either side of the robot's bearing to it (deg)
    reobserve_bearings_deg: Annotated[float, Field(ge=0, le=180)] = 60.0

    @model_validator(mode="after")
    def _ordered(self) -> TrackingConfig:
        if self.camera_min_range_m >= self.camera_max_range_m:
            raise ValueError("camera_min_range_m must be below camera_max_range_m")
        lo, hi = self.reobserve_standoff_m
        if lo > hi:
            raise ValueError(f"reobserve_standoff_m must be [low, high], got {[lo, hi]}")
        return self
