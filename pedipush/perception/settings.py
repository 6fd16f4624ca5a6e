"""Perception settings (the ``perception`` section of the runtime config)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Pos = Annotated[float, Field(gt=0)]


class PerceptionConfig(BaseModel):
    """Stair detection, clutter segmentation and movable-primitive parameters (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # input conditioning
    max_range_m: Pos = 4.0  # points farther from the sensor are ignored
    #: nearer points are ignored (m): below the stereo camera's working range, mostly the robot itself
    min_range_m: Annotated[float, Field(ge=0)] = 0.25
    stair_voxel_m: Pos = 0.025  # downsampling for the stair fit
    #: once a staircase estimate stands, it is fitted on every this-many-th frame (the fused
    #: estimate labels the frames in between; the fit is a third of a frame's cost)
    stair_detect_every: Annotated[int, Field(ge=1)] = 2
    normal_radius_m: Pos = 0.07  # normal estimation radius (m): about three stair voxels, below the smallest rise
    # stair prior (published detector limits)
    rise_range_m: tuple[Pos, Pos] = (0.11, 0.30)  # riser heights the stair prior allows (min, max; m)
    run_range_m: tuple[Pos, Pos] = (0.15, 0.45)  # tread depths the stair prior allows (min, max; m)
    min_width_m: Pos = 0.5  # narrowest staircase of the stair prior (m; not enforced by the detector yet)
    #: a tread level (height-histogram peak) holds at least this many downsampled points
    min_tread_points: Annotated[int, Field(ge=3)] = 25
    # labelling tolerances (grown with the sensor's depth noise σ = d²·σd/(f·b))
    surface_tol_m: Pos = 0.025  # a point within this of a modelled surface takes its label (m; one stair voxel)
    depth_noise_coeff: Annotated[float, Field(ge=0)] = 0.0055  # σ ≈ coeff·d² (ZED 2i at 640 px)
    wall_min_height_m: Pos = 0.15  # a wall rises this much above the tread next to it
    edge_consensus_m: Pos = 0.02  # per-step edges farther than this from the median are outliers
    camera_hfov_deg: Annotated[float, Field(gt=10, lt=170)] = 93.0  # for "edge in view" checks
    # clutter
    #: drop stereo veil points (depth-edge pixels smeared along their rays behind a silhouette,
    #: which widen boxes by 3–6 cm): see ``cloud.veil_mask``
    veil_filter: bool = True
    veil_cell: Pos = 0.005  # image-plane column (tangent units): 1.5 px of a 640 px, 93° ZED image
    veil_row: Pos = 0.001  # image-plane row: a third of a pixel
    #: a veil point lies behind its neighbour by at least this plus the noise band (m)
    veil_min_gap_m: Annotated[float, Field(ge=0)] = 0.01
    #: the noise band: this many σ of the depth noise at the point's range
    veil_noise_sigmas: Annotated[float, Field(ge=0)] = 4.0
    clutter_voxel_m: Pos = 0.02  # clutter candidates are voxelised at this size before clustering (m)
    min_voxel_points: Annotated[int, Field(ge=1)] = 2  # sparser voxels are flying pixels
    #: DBSCAN neighbourhood (m): a little over two clutter voxels, so a cluster bridges one empty voxel
    dbscan_eps_m: Pos = 0.045
    dbscan_min_points: Annotated[int, Field(ge=1)] = 6  # DBSCAN core points need this many neighbours (voxels)
    min_cluster_points: Annotated[int, Field(ge=1)] = 15  # smaller clusters (voxels) are noise
    min_cluster_height_m: Pos = 0.04  # flatter clusters are noise on a tread (m)
    robot_margin_m: Pos = 0.07  # points this close to a robot link are the robot
    #: largest box the robot can push (along, lateral, height); bigger clusters are static
    robot_capability: tuple[Pos, Pos, Pos] = (0.6, 0.7, 0.5)
    # movable primitives
    primitive_step_m: Pos = 0.01  # a primitive's box translation step (m; its resolution)
    primitive_max_length_m: Pos = 2.5  # longest primitive traced (m): beyond any tread's width
    #: other objects are grown by this much: their boxes come from partial views (the bottom
    #: band labelled tread hides a sloped side's foot, and the 1st-percentile extents trim)
    primitive_clearance_m: Annotated[float, Field(ge=0)] = 0.03
    #: most a face turned away from the camera may hide (see ``primitives.hidden_side_slack``)
    primitive_hidden_slack_max_m: Annotated[float, Field(ge=0)] = 0.08
    # fusion
    fuse_reset_distance_m: Pos = 0.4  # a detection this far from the estimate restarts it
    fuse_reset_yaw_rad: Pos = 0.25  # a detection this far in yaw from the estimate restarts it (rad, ≈ 14°)
