"""Force-aware pushing: the tripod's push limit and the governor that ramps the push force."""

from __future__ import annotations

import numpy as np
import pytest

from pedipush.planning.push_force import PushGovernor, ray_exit_distance, tripod_push_limit_n

# stance feet of a tripod pushing with the front-right foot (x forward): fl, hl, hr
STANCE = np.array([[0.35, 0.17, 0.0], [-0.35, 0.17, 0.0], [-0.35, -0.17, 0.0]])
WEIGHT = 32.5 * 9.81
PUSH_Y = np.array([0.0, 1.0, 0.0])  # sideways push (towards the open side), the usual primitive


def test_ray_exit_distance_inside_and_outside() -> None:
    square = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    assert ray_exit_distance(np.zeros(2), np.array([1.0, 0.0]), square) == pytest.approx(1.0)
    assert ray_exit_distance(np.array([0.5, 0.0]), np.array([-1.0, 0.0]), square[::-1]) == pytest.approx(1.5)
    assert ray_exit_distance(np.array([2.0, 0.0]), np.array([1.0, 0.0]), square) is None


def test_tripod_limit_falls_with_lever_and_margin_and_is_capped() -> None:
    com = np.array([-0.12, 0.06, 0.45])  # shifted into the triangle, as the tripod controller does
    low = np.array([0.55, -0.25, 0.10])
    high = low + np.array([0.0, 0.0, 0.20])
    args = (WEIGHT, 0.03, 0.5, 1e6)
    f_low = tripod_push_limit_n(com, STANCE, low, PUSH_Y, *args)
    f_high = tripod_push_limit_n(com, STANCE, high, PUSH_Y, *args)
    assert 0 < f_high < f_low
    # the reaction pushes the CoP to −y: the edge hl–hr is not behind it, the diagonal fl–hr is
    s = ray_exit_distance(com[:2], -PUSH_Y[:2], STANCE[:, :2])
    assert s is not None and f_high == pytest.approx((s - 0.03) * WEIGHT / 0.30)
    assert tripod_push_limit_n(com, STANCE, low, PUSH_Y, WEIGHT, 0.03, 0.5, 40.0) == 40.0
    assert tripod_push_limit_n(com, STANCE, low, PUSH_Y, WEIGHT, 0.03, 0.01, 1e6) == pytest.approx(0.01 * WEIGHT)
    outside = np.array([0.3, -0.3, 0.45])
    assert tripod_push_limit_n(outside, STANCE, low, PUSH_Y, *args) == 0.0


def governor() -> PushGovernor:
    return PushGovernor(0.01, 0.04, 0.008, 0.02, 0.08, 4.0, 15.0)


def run_still(gov: PushGovernor, force_per_m: float, limit_n: float, seconds: float, tilt=lambda f: 0.0):
    """The foot stays put against an object; the leg's force grows with the lead (an impedance)."""
    foot = np.zeros(3)
    gov.reset(0.0)
    leads, t = [], 0.0
    while t < seconds:
        target = gov.target(foot + np.array([0.0, 1.0, 0.0]), foot)
        lead = float(np.linalg.norm(target - foot))
        f = force_per_m * lead
        gov.update(t, foot, f, limit_n, tilt(f))
        leads.append(lead)
        t += 0.02
    return np.array(leads), t


def test_force_ramps_to_the_limit_and_the_stall_counts_from_there() -> None:
    gov = governor()
    leads, t = run_still(gov, force_per_m=1500.0, limit_n=45.0, seconds=6.0)
    # the first contact's 40 mm lead (60 N) is cut back to the limit at once; once the foot stands
    # still it presses gently, then ramps to the limit and holds there
    assert 1500.0 * leads[1:].max() <= 45.0 * 1.02 and leads[15] < 0.012
    assert gov.peak_force_n >= 45.0 * 0.95
    stall = gov.stalled_for(t)
    ramp_s = 0.2 + (45.0 / 1500.0 - 0.008) / 0.02
    assert 6.0 - ramp_s - 0.1 < stall < 6.0 - ramp_s + 0.1
    assert gov.why_saturated == "the force limit" and "limit 45 N" in gov.describe() and gov.at_force


def test_a_stiff_leg_stops_at_its_largest_lead_a_tilt_backs_off() -> None:
    gov = governor()
    leads, t = run_still(gov, force_per_m=300.0, limit_n=70.0, seconds=6.0)
    assert leads[20] < 0.012  # a foot that has just stopped presses gently, then ramps
    assert leads.max() == pytest.approx(0.08, abs=1e-3) and gov.stalled_for(t) > 1.5
    assert gov.why_saturated == "the largest lead (80 mm)"
    assert not gov.at_force  # 24 N of a 70 N limit at the largest lead: the leg is at its reach
    gov = governor()
    leads, t = run_still(gov, force_per_m=1500.0, limit_n=70.0, seconds=6.0, tilt=lambda f: f / 8.0)
    assert 1500.0 * leads[-50:].max() < 4.0 * 8.0 * 1.2  # held near the 4° tilt margin (32 N)
    assert gov.why_saturated == "the body tilted"


def test_an_object_that_gives_way_resets_the_stall_and_keeps_the_breakaway_lead() -> None:
    gov = governor()
    gov.reset(0.0)
    foot, t = np.zeros(3), 0.0
    moved_at = None
    while t < 5.0:
        target = gov.target(foot + np.array([0.0, 1.0, 0.0]), foot)
        lead = float(np.linalg.norm(target - foot))
        if 1500.0 * lead > 30.0 or moved_at is not None:  # static friction broken at 30 N: it slides
            moved_at = t if moved_at is None else moved_at
            foot = foot + np.array([0.0, 0.02, 0.0])
        gov.update(t, foot, 1500.0 * lead, 70.0, 0.0)
        t += 0.02
    assert moved_at is not None and gov.stalled_for(t) == 0.0
    # while it slides the lead stays at the lead that broke it loose (not back at the hold lead)
    assert float(np.linalg.norm(gov.target(foot + np.array([0, 1.0, 0]), foot) - foot)) >= 0.04


def test_an_object_that_already_moved_is_held_gently_not_ramped() -> None:
    """Blocked after it gave way (against a wall): no movability test, the hold lead only."""
    gov = governor()
    gov.reset(0.0)
    foot, t, leads = np.zeros(3), 0.0, []
    while t < 3.0:
        target = gov.target(foot + np.array([0.0, 1.0, 0.0]), foot)
        leads.append(float(np.linalg.norm(target - foot)))
        gov.update(t, foot, 1500.0 * leads[-1], 45.0, 0.0, ramp=False)
        t += 0.02
    assert max(leads[20:]) <= 0.008 + 1e-9 and gov.stalled_for(t) > 2.5
    assert gov.why_saturated == "a stop after the object had moved"


def test_a_tripod_at_its_limit_stops_pressing_below_the_hold_lead() -> None:
    """The leg's servos are stiff (4.4 kN/m: 35 N at the 8 mm hold lead). With the tripod's limit
    at 0 (its CoM at the stability margin, the body tipping) the lead must go to zero, not rest
    at the hold lead and press on; the stall still counts, at the force limit."""
    gov = governor()
    leads, t = run_still(gov, force_per_m=4400.0, limit_n=0.0, seconds=2.0)
    assert leads[0] == pytest.approx(0.04)  # the free approach's lead at first contact
    assert 4400.0 * leads[3:].max() < 2.0  # then at most one ramp step (0.4 mm) at a time
    assert gov.stalled_for(t) > 1.5 and gov.why_saturated == "the force limit" and gov.at_force
    leads, t = run_still(governor(), force_per_m=4400.0, limit_n=20.0, seconds=3.0)
    assert 4400.0 * leads[10:].max() <= 20.0 * 1.1  # held at the limit, below the hold lead's 35 N


def test_a_foot_that_backed_off_keeps_its_stall_when_the_contact_estimate_drops() -> None:
    gov = governor()
    run_still(gov, force_per_m=4400.0, limit_n=0.0, seconds=1.0)
    stalled = gov.stalled_for(1.0)
    foot = np.zeros(3)
    gov.lose_contact(foot + np.array([0.0, -0.003, 0.0]))  # no force, so no contact: still there
    assert gov.stalled_for(1.0) == pytest.approx(stalled)
    assert float(np.linalg.norm(gov.target(foot + np.array([0, 1.0, 0]), foot))) < 0.001  # no new strike
    gov.lose_contact(foot + np.array([0.0, -0.05, 0.0]))  # the foot left the object: a new contact
    assert gov.stalled_for(1.0) == 0.0
    assert float(np.linalg.norm(gov.target(foot + np.array([0, 1.0, 0]), foot) - foot)) == pytest.approx(0.04)


def test_a_foot_sliding_along_the_face_of_an_object_has_not_moved_it() -> None:
    """A foot that slips 2 cm sideways on a rock's face (the push is along +y) keeps its stall
    and its lead; only progress along the push counts as the object giving way."""
    gov = governor()
    gov.reset(0.0, np.array([0.0, 1.0, 0.0]))
    foot, t = np.zeros(3), 0.0
    while t < 1.5:
        target = gov.target(foot + np.array([0.0, 1.0, 0.0]), foot)
        gov.update(t, foot, 4400.0 * float(np.linalg.norm(target - foot)), 45.0, 0.0)
        t += 0.02
    stalled, lead = gov.stalled_for(t), float(np.linalg.norm(gov.target(foot + np.array([0, 1.0, 0]), foot) - foot))
    slid = foot + np.array([0.02, 0.002, 0.01])
    gov.update(t, slid, 4400.0 * lead, 45.0, 0.0)
    assert gov.stalled_for(t) == pytest.approx(stalled)
    assert float(np.linalg.norm(gov.target(slid + np.array([0, 1.0, 0]), slid) - slid)) <= lead + 1e-9
