"""Force-aware pushing: the largest push force the tripod holds, and the push command that ramps
the force up to it before an object is called immovable.

The push is an impedance command: the foot target leads the measured foot, and the lead sets the
force the leg's joint servos apply. A foot that stops in contact (the object resists) gets a lead
that grows slowly, from a gentle hold, while the force estimated from the leg's joint torques
stays below the tripod's limit and the body stays level; at the limit (or on a tilt) the lead
backs off and holds. Only a foot that stays still *at that force* for the stall window marks the
object static — an object that resists beyond the margin is a stall, never a fall.
"""

from __future__ import annotations

import math

import numpy as np

from pedipush.world.geometry import FloatArray

G = 9.81
#: the push reaction is taken to act at least this high above the stance feet (m): a foot at or
#: below their height still loads the support triangle's rear edge a little
MIN_LEVER_M = 0.05
#: the foot counts as standing still in contact after this long within the stall radius (s)
STILL_BEFORE_RAMP_S = 0.2
#: at the force limit the lead shrinks this many times faster than it ramps up (at least)
BACKOFF_RATE = 2.0
#: a stall at the largest lead tests the object only if the force reached this share of the limit
AT_FORCE_SHARE = 0.8
#: on a tilt the lead is cut to this share of itself at every update (the body tips in tenths
#: of a second: 60 N tilted a tripod past 8° within 0.4 s, measured)
TILT_BACKOFF_SHARE = 0.7
#: why a stall pressed as hard as the tripod allows
TILT_WHY, LIMIT_WHY = "the body tilted", "the force limit"


def ray_exit_distance(origin: FloatArray, direction: FloatArray, polygon: FloatArray) -> float | None:
    """Distance from ``origin`` (2,) along the unit ``direction`` (2,) to the boundary of the convex
    ``polygon`` (K, 2; any vertex order); None when the origin is outside the polygon."""
    k = len(polygon)
    centroid = polygon.mean(axis=0)
    order = np.argsort(np.arctan2(polygon[:, 1] - centroid[1], polygon[:, 0] - centroid[0]))
    poly = polygon[order]
    best = math.inf
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        edge = b - a
        normal = np.array([edge[1], -edge[0]])  # outward for a counter-clockwise polygon
        inside = float(normal @ (origin - a))
        if inside > 0:
            return None
        rate = float(normal @ direction)
        if rate > 0:
            best = min(best, -inside / rate)
    return best if math.isfinite(best) else None


def tripod_push_limit_n(
    com: FloatArray,
    stance_feet: FloatArray,
    foot: FloatArray,
    direction: FloatArray,
    weight_n: float,
    margin_m: float,
    stance_friction: float,
    cap_n: float,
) -> float:
    """The largest horizontal push along ``direction`` a tripod holds statically (N).

    The object pushes back on the foot: a horizontal force F at height h above the stance feet
    moves the stance feet's centre of pressure back, against the push, by F·h / (m g). It must
    stay ``margin_m`` inside the support triangle (the stance feet), so F ≤ (s − margin)·m g / h
    with s the CoM's distance to the triangle's edge behind it; the stance feet must not slide,
    F ≤ μ m g; and at most ``cap_n`` (what the leg is allowed to push). 0 when the CoM is not
    over the triangle.
    """
    d = np.asarray(direction[:2], dtype=np.float64)
    d = d / max(float(np.linalg.norm(d)), 1e-9)
    s = ray_exit_distance(np.asarray(com[:2], dtype=np.float64), -d, np.asarray(stance_feet)[:, :2])
    if s is None:
        return 0.0
    lever = max(float(foot[2] - np.mean(stance_feet[:, 2])), MIN_LEVER_M)
    tip = max(s - margin_m, 0.0) * weight_n / lever
    return float(min(cap_n, tip, stance_friction * weight_n))


class PushGovernor:
    """The push command's lead and the stall test of one push (see the module docstring).

    Feed every executor tick of the push with :meth:`update`; :meth:`target` bounds the planned
    target's lead; :meth:`stalled_for` is how long the foot has stood still in contact *at the
    force limit* (0 before the ramp has reached it).
    """

    def __init__(
        self,
        eps_m: float,
        max_lead_m: float,
        hold_lead_m: float,
        ramp_m_s: float,
        ramp_max_lead_m: float,
        tilt_margin_deg: float,
        tilt_rate_deg_s: float,
    ) -> None:
        self.eps_m, self.max_lead_m, self.hold_lead_m = eps_m, max_lead_m, hold_lead_m
        self.ramp_m_s, self.ramp_max_lead_m = ramp_m_s, ramp_max_lead_m
        self.tilt_margin_deg, self.tilt_rate_deg_s = tilt_margin_deg, tilt_rate_deg_s
        self.reset()

    def reset(self, tilt_deg: float | None = None, direction: FloatArray | None = None) -> None:
        """A new push (``tilt_deg``: the body tilt it starts from; ``direction``: the push's, in
        which a foot must advance to count as moving: a foot that slides along the face of an
        object that does not give way has not moved it)."""
        self._tilt0 = 0.0 if tilt_deg is None else tilt_deg
        self._u = None if direction is None else np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
        self._breakaway_lead = self.max_lead_m
        self._lead = self.max_lead_m
        self._ramping = False
        self._anchor: tuple[float, FloatArray] | None = None
        self._saturated_since: float | None = None
        self._last: tuple[float, float] | None = None
        self.peak_force_n = 0.0
        self.force_n, self.limit_n = 0.0, math.inf  # the latest estimate and limit
        self.why_saturated = ""

    def lose_contact(self, foot: FloatArray | None = None) -> None:
        """The contact estimate dropped. A foot that backed off at the tripod's limit (or on a
        tilt) and still stands where it stalled rests against the object it could not move: the
        stall goes on, without a new full lead (which would strike the object again)."""
        if (
            foot is not None
            and self._anchor is not None
            and self._saturated_since is not None
            and self.why_saturated in (TILT_WHY, LIMIT_WHY)
            and self._moved_m(foot, signed=False) <= self.eps_m
        ):
            return
        self._anchor, self._saturated_since, self._last = None, None, None
        self._lead, self._ramping = self._breakaway_lead, False

    def _moved_m(self, foot: FloatArray, signed: bool = True) -> float:
        """How far the foot has moved from where it stopped: along the push when it is known
        (``signed``: forward; else either way), else in any direction."""
        assert self._anchor is not None
        d = np.asarray(foot) - self._anchor[1]
        if self._u is None:
            return float(np.linalg.norm(d))
        along = float(d @ self._u)
        return along if signed else abs(along)

    def tilt_change_deg(self, tilt_deg: float) -> float:
        """The body's tilt change since the push began."""
        return tilt_deg - self._tilt0

    @property
    def watching(self) -> bool:
        return self._anchor is not None

    def still_for(self, now_s: float) -> float:
        return 0.0 if self._anchor is None else now_s - self._anchor[0]

    def stalled_for(self, now_s: float) -> float:
        return 0.0 if self._saturated_since is None else now_s - self._saturated_since

    def update(
        self, now_s: float, foot: FloatArray, force_n: float, limit_n: float, tilt_deg: float, ramp: bool = True
    ) -> None:
        """One tick in contact: ``force_n`` the estimated push force along the push, ``limit_n``
        the tripod's limit now, ``tilt_deg`` the body tilt. ``ramp``: a stall is a movability
        test (the object has not given way yet); without it, a foot that stops holds gently (an
        object that moved and stopped is blocked by a wall or another object, not tested)."""
        dt = 0.0 if self._last is None else now_s - self._last[0]
        tilt_rate = 0.0 if self._last is None or dt <= 0 else abs(tilt_deg - self._last[1]) / dt
        self._last = (now_s, tilt_deg)
        self.peak_force_n = max(self.peak_force_n, force_n)
        self.force_n, self.limit_n = force_n, limit_n
        if self._anchor is None or self._moved_m(foot) > self.eps_m:
            if self._ramping:  # the object gave way at this lead: keep it while it slides
                self._breakaway_lead = max(self._breakaway_lead, self._lead)
                self._lead, self._ramping = self._breakaway_lead, False
            self._anchor, self._saturated_since = (now_s, np.array(foot)), None
        still = self.still_for(now_s) >= STILL_BEFORE_RAMP_S
        tilted = self.tilt_change_deg(tilt_deg) > self.tilt_margin_deg or tilt_rate > self.tilt_rate_deg_s
        if tilted or force_n >= limit_n:  # regulate around the limit: back off, ramp again below it
            lead = self._lead - BACKOFF_RATE * self.ramp_m_s * dt
            if tilted:
                lead = min(lead, TILT_BACKOFF_SHARE * self._lead)
            if force_n >= limit_n and force_n > 0:  # an impedance: the force scales with the lead
                lead = min(lead, self._lead * max(limit_n, 0.0) / force_n)
            # no floor at the hold lead: the leg's servos are stiff (35 N at the 8 mm hold lead,
            # measured), and a tripod at its limit must not press at all
            self._lead = max(0.0, lead)
            if still:
                self._saturate(now_s, TILT_WHY if tilted else LIMIT_WHY)
        elif still and not ramp:
            self._lead = min(self._lead, self.hold_lead_m)
            self._saturate(now_s, "a stop after the object had moved")
        elif still and not self._ramping:  # it has just stopped: start gently, then ramp
            self._lead, self._ramping = min(self._lead, self.hold_lead_m), True
        elif still and self._lead >= self.ramp_max_lead_m:
            self._saturate(now_s, self._largest_lead_why)
        elif still:
            self._lead = min(self.ramp_max_lead_m, self._lead + self.ramp_m_s * dt)

    @property
    def at_force(self) -> bool:
        """The stall pressed the object as hard as allowed (or the body tilted): a movability
        test. At the largest lead with a small force the leg is at its reach, not pressing."""
        return self.why_saturated != self._largest_lead_why or self.force_n >= AT_FORCE_SHARE * self.limit_n

    @property
    def _largest_lead_why(self) -> str:
        return f"the largest lead ({self.ramp_max_lead_m * 1e3:.0f} mm)"

    def describe(self) -> str:
        """The stall's force, e.g. ``44 N (limit 45 N, reached the force limit)``."""
        return f"{self.force_n:.0f} N (limit {self.limit_n:.0f} N, reached {self.why_saturated})"

    def _saturate(self, now_s: float, why: str) -> None:
        if self._saturated_since is None:
            self._saturated_since, self.why_saturated = now_s, why

    def target(self, target: FloatArray, foot: FloatArray) -> FloatArray:
        """The planned push target, led at most by the current lead ahead of the measured foot."""
        lead = target - foot
        n = float(np.linalg.norm(lead))
        return np.asarray(foot + lead * (self._lead / n)) if n > self._lead else target

    @property
    def ramp_time_s(self) -> float:
        """Longest time the ramp takes from the hold lead to its largest lead."""
        return STILL_BEFORE_RAMP_S + max(self.ramp_max_lead_m - self.hold_lead_m, 0.0) / self.ramp_m_s
