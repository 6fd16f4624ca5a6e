"""``pedipush run --robot spot`` end to end against a fake Spot (own process) serving a sim scene.

The fake runs the MuJoCo sim on its realtime physics thread and serves the sim's ZED as the
image source ``zed_depth``; the runtime runs here through the unmodified driver + bosdyn-client.
Outcomes are judged with the dry run's rule on the fake's ground truth (test hook ``truth``).

Timing margins: hil_helpers.SHARED_BOX_SETS (the issue's with PEDIPUSH_HIL_ISSUE_MARGINS=1).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from pathlib import Path

import pytest
from hil_helpers import TEST_PASSWORD, FakeSpotProcess, e2e_timing_sets, run_outcomes
from typer.testing import CliRunner

from cli.main import app
from pedipush.config import DEFAULT_SCENE


@pytest.fixture
def fake_proc(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    from sim_backend.fake_spot.server import DEFAULT_USERNAME

    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
    fake = FakeSpotProcess(DEFAULT_SCENE, tmp_path / "fake.log")
    try:
        yield fake
    finally:
        fake.close()


def _run_args(fake: FakeSpotProcess, out: Path) -> list[str]:
    args = [
        "run",
        "--robot",
        "spot",
        "--hostname",
        fake.host,
        "--port",
        str(fake.port),
        "--ca-cert",
        fake.ca,
        "--scene",
        str(DEFAULT_SCENE),
        "--json",
        "--no-rerun",
        "--out",
        str(out),
    ]
    for s in e2e_timing_sets():  # see hil_helpers.SHARED_BOX_SETS
        args += ["--set", s]
    return args


def _last_json(text: str) -> dict:
    lines = [ln for ln in text.splitlines() if ln.strip().startswith("{")]
    assert lines, text[-3000:]
    return json.loads(lines[-1])


def _error_lines(output: str) -> list[str]:
    return [ln for ln in output.splitlines() if ln.startswith("error:")]


def test_run_spot_end_to_end_matches_dry_run(fake_proc: FakeSpotProcess, tmp_path: Path) -> None:
    t0 = time.perf_counter()
    res = CliRunner().invoke(app, _run_args(fake_proc, tmp_path / "spot"))
    wall_spot = time.perf_counter() - t0
    assert res.exit_code in (0, 1), res.output[-3000:]  # 1: the run ended but did not succeed
    truth = fake_proc.ask("truth")["objects"]
    stats = fake_proc.ask("stats")
    summary = _last_json(res.stdout)
    spot = run_outcomes(summary, truth)
    print(
        f"\nfastest joint under joint control (measured by the fake): "
        f"{stats['joint_stream']['max_joint_speed_rad_s']} rad/s; behaviour faults: "
        f"{stats['behavior_faults'] or 'none'}"
    )
    t1 = time.perf_counter()
    dry_res = CliRunner().invoke(app, ["dry-run", "--json", "--no-rerun", "--out", str(tmp_path / "dry")])
    wall_dry = time.perf_counter() - t1
    assert dry_res.exit_code in (0, 1), dry_res.output[-3000:]
    dry = _last_json(dry_res.stdout)
    js = summary["joint_stream"]
    print(
        f"\nspot run: success {summary['success']}, climbed {summary['climbed']}, failure "
        f"{summary['failure']}, {summary['wall_time_s']:.1f} s run ({wall_spot:.0f} s with bring-up)"
    )
    print(
        f"  joint stream: sent {js['sent']} + {js['repeats']} repeats, acked {js['acked']}, "
        f"latency p50 {js['p50_ms']:.1f} / p99 {js['p99_ms']:.1f} ms, max gap {js['max_gap_ms']:.0f} ms; "
        f"fake applied {stats['joint_stream']['applied']}, expired {stats['joint_stream']['expired']}"
    )
    print(f"  rates: { {k: (v['p99_ms'], v['overruns']) for k, v in summary['rates'].items()} }")
    print(
        f"dry run: success {dry['success']}, climbed {dry['climbed']}, sim {dry['sim_time_s']:.1f} s "
        f"({wall_dry:.0f} s wall)"
    )
    for s, d in zip(spot, dry["objects"], strict=True):
        print(
            f"  object {s['index']} {s['kind']}: spot {s['outcome']} at {s['final_true_center']} "
            f"(tracking err {s['tracking_error_m']}) | dry run {d['outcome']} at "
            f"{d['final_true_center']} (tracking err {d['final_tracking_error_m']})"
        )
    assert summary["tasks"], "the spot run planned no task"
    assert sum(t["pushes"] for t in summary["tasks"]) >= 1, summary["tasks"]
    assert stats["joint_stream"]["applied"] > 1000  # the policy really drove the sim's motors
    assert not stats["behavior_faults"]  # the policy stays under the driver's velocity limit
    assert summary["failure"] is None and summary["climbed"] == dry["climbed"]
    # The same outcome per object as the dry run (same scene and trial: same initial pose), and
    # physically the same push: pushed the same way, the object moved at least as far as in the
    # dry run (−5 cm).
    for s, d, t in zip(spot, dry["objects"], truth, strict=True):
        moved_spot = _dist_xy(s["final_true_center"], t["initial_true_center"])
        moved_dry = _dist_xy(d["final_true_center"], t["initial_true_center"])
        print(
            f"  object {s['index']}: pushed {moved_spot:.3f} m (spot) vs {moved_dry:.3f} m (dry run); "
            f"outcome {'same' if s['outcome'] == d['outcome'] else 'DIFFERENT'}"
        )
    for s, d, t in zip(spot, dry["objects"], truth, strict=True):
        assert s["outcome"] == d["outcome"], (s, d)
        if _side(s["final_true_center"], t) != _side(d["final_true_center"], t):
            # a box near the corridor's middle may be pushed to either side (the plan follows
            # what perception saw, and the realtime run sees other frames than the dry run):
            # a mirrored push is judged by its outcome on the fake's truth, not by the distance
            print(f"  object {s['index']}: pushed to the other side than in the dry run")
            continue
        assert (
            _dist_xy(s["final_true_center"], t["initial_true_center"])
            >= _dist_xy(d["final_true_center"], t["initial_true_center"]) - 0.05
        ), (s, d)


def _side(final: list[float], t: dict) -> int:
    """Which way (world y) the object moved: +1, −1, or 0 (by less than 5 cm)."""
    dy = final[1] - t["initial_true_center"][1]
    return 0 if abs(dy) < 0.05 else (1 if dy > 0 else -1)


def _dist_xy(a: list[float], b: list[float]) -> float:
    return float(((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5)


class _PushWatcher(logging.Handler):
    """Sets ``event`` when the executor logs its transition into the push phase."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.event = threading.Event()

    def emit(self, record: logging.LogRecord) -> None:
        if "→ push " in record.getMessage():
            self.event.set()


def take_lease_as_tablet(fake: FakeSpotProcess) -> None:
    """A second, real bosdyn-client (the "tablet") takes the body lease."""
    import bosdyn.client
    from bosdyn.client.lease import LeaseClient

    from sim_backend.fake_spot.server import DEFAULT_USERNAME

    sdk = bosdyn.client.create_standard_sdk("tablet")
    sdk.load_robot_cert(fake.ca)
    robot = sdk.create_robot(fake.host)
    robot.update_secure_channel_port(fake.port)
    robot.authenticate(DEFAULT_USERNAME, TEST_PASSWORD, timeout=10.0)
    try:
        robot.ensure_client(LeaseClient.default_service_name).take(timeout=10.0)
    finally:
        robot.shutdown()


def _run_with_fault(fake: FakeSpotProcess, out: Path, fault: str) -> tuple[object, dict, dict, float]:
    """Run the CLI; when the push starts, inject ``fault`` into the fake (``take-lease``: a second
    bosdyn-client takes the lease). Returns the CLI result, the fake's stats at the fault, at the
    end, and the seconds from the fault to the CLI's exit."""
    watcher = _PushWatcher()
    logger = logging.getLogger("pedipush.planning.executor")
    level = logger.level
    logger.addHandler(watcher)
    logger.setLevel(logging.INFO)
    at_fault: dict = {}
    fault_t = [0.0]

    def inject() -> None:
        if watcher.event.wait(150.0):
            time.sleep(0.5)  # well inside the push (it lasts ~2 s)
            fault_t[0] = time.perf_counter()
            if fault == "take-lease":
                take_lease_as_tablet(fake)
            else:
                assert fake.ask(fault)["ok"]
            at_fault.update(fake.ask("stats"))

    th = threading.Thread(target=inject, daemon=True)
    th.start()
    try:
        res = CliRunner().invoke(app, _run_args(fake, out))
    finally:
        logger.removeHandler(watcher)
        logger.setLevel(level)
    end_t = time.perf_counter()
    th.join(timeout=10.0)
    assert watcher.event.is_set(), f"the run never reached the push phase:\n{res.output[-3000:]}"
    assert at_fault, "the fault was not injected"
    return res, at_fault, fake.ask("stats"), end_t - fault_t[0]


def test_lease_taken_mid_push_by_a_second_client_exits_4(fake_proc: FakeSpotProcess, tmp_path: Path) -> None:
    res, at_fault, end, dt = _run_with_fault(fake_proc, tmp_path / "run", "take-lease")
    errors = _error_lines(res.output)
    after = end["joint_stream"]["applied"] - at_fault["joint_stream"]["applied"]
    print(
        f"\nlease taken mid-push: exit {res.exit_code} {dt:.2f} s after the take; {errors}; "
        f"joint commands applied after the take: {after}; fastest joint under joint control "
        f"{end['joint_stream']['max_joint_speed_rad_s']} rad/s"
    )
    assert res.exit_code == 4, res.output[-3000:]
    assert len(errors) == 1 and "lease revoked" in errors[0] and "safety stop" in errors[0]
    assert "tablet" in errors[0]
    assert after == 0  # the robot applied nothing from the old lease holder
    ev = end["events"]
    i = ev.index(next(e for e in ev if e.startswith("lease revoked")))
    assert "joint control ended: lease revoked" in ev[i - 2 : i + 1]  # ended before the take's reply
    assert end["lease_owner"].startswith("tablet")
    assert TEST_PASSWORD not in res.output


def test_estop_mid_run_ends_with_the_estop_reason(fake_proc: FakeSpotProcess, tmp_path: Path) -> None:
    res, at_fault, end, dt = _run_with_fault(fake_proc, tmp_path / "run", "estop")
    errors = _error_lines(res.output)
    after = end["joint_stream"]["applied"] - at_fault["joint_stream"]["applied"]
    print(
        f"\nE-Stop mid-push: exit {res.exit_code} {dt:.2f} s after the fault; {errors}; "
        f"joint commands applied after the E-Stop: {after}; motors on: {end['motors_on']}"
    )
    assert res.exit_code == 4, res.output[-3000:]
    assert len(errors) == 1 and "E-Stop" in errors[0]
    assert "motors cut by E-Stop" in end["events"]
    assert not end["motors_on"] and after == 0
