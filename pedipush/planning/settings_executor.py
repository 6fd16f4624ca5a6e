"""Executor settings (Algorithm 1 thresholds and timeouts)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Pos = Annotated[float, Field(gt=0)]


class ExecutorSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    stall_window_s: Pos = 5.0  # foot in contact and not moving this long ⇒ object static
    stall_eps_m: Pos = 0.01  # "not moving": foot stays within this radius
    #: partial pushes retried (and primitive extensions taken) at most this often per task
    max_retries: Annotated[int, Field(ge=0, le=20)] = 3
    #: a task whose push has no foot path turns to the other primitive when it is at least this long
    min_switch_primitive_m: Pos = 0.05
    partial_push_thresh_m: Pos = 0.05  # THRESH of Algorithm 1
    # a push that ends more than this short of a primitive stopped by a wall (or another object) is
    # topped up (one of the retries): that end already keeps the primitive's clearance, and THRESH
    # short of it the object is out of the success tolerance at the wall
    top_up_short_m: Pos = 0.02
    # contact while more than this of the approach path is left (m; the foot path ends at the push's
    # contact point, its last few cm the engage): a leg link caught on a tread nose or an object
    # before the foot reached the object; the approach stops and the task ends, leg back first
    approach_contact_m: Pos = 0.10
    # … and only when it presses or holds the foot back: a weak contact estimate with the foot on
    # its path is the torque estimator's noise (2-3 N read on a loaded 2-core box, the fake Spot's
    # state stream 50-250 ms late at times). A shin caught on a tread nose read 13 N on its first
    # contact tick (seen on the evaluation set: distribution preset, scene gen-1000000-0002);
    # waiting for the foot to be held back instead, the approach stopped at 41 N and the tripod
    # fell. The approaching foot trails its path by 1.0-1.2 cm (median), 1.4-1.5 cm (p95) on the
    # default and walled-box-can dry runs.
    approach_caught_force_n: Pos = 8.0  # N at the foot (joint-torque estimate): stop at once
    approach_held_back_m: Pos = 0.04  # m behind the path point, on two ticks in a row: stop
    # a leg caught on the approach: the next approach pushes this much higher (m), up to this
    # many times (0: the task ends). In the sim the caught link was the shin, 4 mm into the nose
    # of the object's tread, the foot 7 cm above that tread (dev seeds: 18 of 120 trials failed so)
    caught_raise_m: Pos = 0.03
    caught_max_raises: Annotated[int, Field(ge=0, le=5)] = 2
    # a push whose foot met nothing (its estimated force never above this, N) and left the object
    # short: the retry pushes at the object's top edge. Dev seeds: the foot at 7 cm went through
    # the open side of hollow frames (bars at the edges only) with 0–4 N, in 5 of 10 partial pushes
    push_miss_force_n: Pos = 5.0
    # a retreat whose foot is held above its path (by this much, m) while it presses down on
    # something (the estimated force's downward part above this, N) ends at once: the controller's
    # own return (up, back over the foothold, down) takes the foot home. Dev seeds, gen-200-0004:
    # the retreat lowered the foot onto a frame's top bar and kept lowering its target 13 cm
    # below it; the foot pressed 240 N into the frame and the tripod fell
    retreat_press_force_n: Pos = 25.0
    retreat_press_lag_m: Pos = 0.02
    observe_timeout_s: Pos = 3.0  # wait this long for a post-push visual update
    walk_timeout_s: Pos = 40.0  # one walk (a leg of a route) must finish within this (s)
    climb_timeout_s: Pos = 90.0  # the climb walk must finish within this (s)
    tripod_timeout_s: Pos = 8.0  # the tripod stance must be established within this (s)
    stand_timeout_s: Pos = 5.0  # four-leg stance after a task: waited for at most this long (s)
    push_max_lead_m: Pos = 0.04  # the push target leads the measured foot by at most this
    push_hold_lead_m: Pos = 0.008  # … and by this once the foot stands still in contact (stall watch)
    # force-aware pushing (planning/push_force.py): a foot held still in contact ramps its lead
    # from the hold lead, raising the push force, up to the tripod's limit; only a stall at that
    # limit marks the object static
    push_ramp_m_s: Pos = 0.02  # the lead grows this fast while the foot stands still in contact
    push_ramp_max_lead_m: Pos = 0.08  # and at most to this
    #: the most the leg pushes (N). Measured on the sim's tripod (nominal and randomised plant,
    #: known forces at the foot): 40 N held in every direction, 60 N tipped it past the 8° abort
    #: in one. Heavier pushes (a 9 kg crate at μ 0.6 needs 53 N) are stalls, never falls.
    push_max_force_n: Pos = 45.0
    #: the stance feet's centre of pressure stays this far inside the support triangle (m)
    push_stability_margin_m: Annotated[float, Field(ge=0)] = 0.03
    push_stance_friction: Pos = 0.5  # the stance feet's friction assumed for the slip limit
    #: body tilt change from the push's start (deg) or tilt rate (deg/s) that backs the force off
    push_tilt_margin_deg: Pos = 4.0
    push_tilt_rate_deg_s: Pos = 15.0
    #: … and a tilt change this much past that margin, in contact, ends the push at once (an object
    #: that tips the tripod before it moves is immovable for this robot)
    push_tilt_end_deg: Pos = 2.0
    approach_line_m: Pos = 0.65  # stance changes move sideways this far in front of the first riser
    step_back_m: Pos = 0.45  # fallback re-observation: back off this far along the stairs
    climb: bool = True  # climb the cleared stairs after the last task
