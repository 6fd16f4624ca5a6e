"""The product's matrix: every registered backend × policy × shipped scene builds, steps a little and
tears down through the one runner (pedipush.eval.runner).

- ``sim``: the scene's MuJoCo world, lockstep, 0.5 s of sim time.
- ``fake``: hal's in-memory robot (the scene gives the camera model), 0.5 s of its clock.
- ``spot``: the real driver over bosdyn-client against a fake Spot process serving the scene
  (realtime, perception in the session's own process; the HIL tests' shared-box timing margins),
  1 s of wall time.

Each trial ends on the timeout (no trial gets far enough to plan): what is checked is that it
built, that the control task commanded the robot, and that the backend and every thread or child
process it started are gone afterwards.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import torch
import yaml

from hal.registry import registered_backends
from pedipush.config import load_config, shipped_scenes
from pedipush.control.observation import ObservationBuilder
from pedipush.eval.runner import Trial, TrialSpec

sys.path.insert(0, str(Path(__file__).resolve().parent / "hil"))
from hil_helpers import SHARED_BOX_SETS, TEST_PASSWORD, FakeSpotProcess

SCENES = shipped_scenes()
POLICIES = ["model_based", "learned"]
#: clock seconds each trial runs (sim / fake: sim time; spot: wall time)
STEP_S = {"sim": 0.5, "fake": 0.5, "spot": 1.0}
#: threads that outlive a trial: the sim camera's process-wide ray-casting pool; bosdyn's token
#: refresher, which SpotSession.close() leaves running (Robot.shutdown() closes the channels only;
#: Sdk.clear_robots() would stop it: reported to the driver's owner)
OUTLIVING_THREADS = ("zed-rays", "token_manager")

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _target_name(t: threading.Thread) -> str:
    """``module.qualname`` of a live thread's target (Thread keeps it until its run ends)."""
    fn = getattr(t, "_target", None)
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', '?')}" if fn is not None else "?"


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny TorchScript policy (one hidden layer, zero output: it holds its default pose)."""
    n_in = ObservationBuilder(load_config().control.height_scan).size
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(n_in, 16), torch.nn.ELU(), torch.nn.Linear(16, 12))
    with torch.no_grad():
        net[-1].weight.zero_()
        net[-1].bias.zero_()
    path = tmp_path_factory.mktemp("policy") / "tiny.pt"
    torch.jit.trace(net.eval(), torch.zeros(1, n_in)).save(str(path))
    order = [f"{leg}_{j}" for j in ("hx", "hy", "kn") for leg in ("fl", "fr", "hl", "hr")]
    sidecar = {
        "joint_order": order,
        "default_pose": [0.1, -0.1, 0.1, -0.1] + [0.9] * 4 + [-1.5] * 4,
        "action_scale": 0.5,
        "kp": 60.0,
        "kd": 1.5,
        "height_scan_points": 187,
    }
    path.with_suffix(".yaml").write_text(yaml.safe_dump(sidecar))
    return path


class _FakeSpots:
    """One fake Spot process at a time (its own GIL, as a robot is its own machine), kept while
    consecutive parameters share its scene."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.scene: Path | None = None
        self.proc: FakeSpotProcess | None = None

    def serving(self, scene: Path) -> FakeSpotProcess:
        if self.scene != scene or self.proc is None:
            self.close()
            self.proc = FakeSpotProcess(scene, self.log_dir / f"{scene.stem}.log")
            self.scene = scene
        return self.proc

    def close(self) -> None:
        if self.proc is not None:
            self.proc.close()
        self.proc, self.scene = None, None


@pytest.fixture(scope="module")
def fake_spots(tmp_path_factory: pytest.TempPathFactory) -> Iterator[_FakeSpots]:
    spots = _FakeSpots(tmp_path_factory.mktemp("fake-spot"))
    try:
        yield spots
    finally:
        spots.close()


def _spec(
    backend: str, policy: str, scene: Path, tiny: Path, spots: _FakeSpots, monkeypatch: pytest.MonkeyPatch
) -> TrialSpec:
    sets = [f"control.policy={policy}", f"eval.trial_timeout_s={STEP_S[backend]}"]
    if policy == "learned":
        sets.append(f"control.learned.policy_path={tiny}")
    if backend == "spot":
        from sim_backend.fake_spot.server import DEFAULT_USERNAME
        from sim_backend.fake_spot.zed_source import ZED_SOURCE

        monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", DEFAULT_USERNAME)
        monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", TEST_PASSWORD)
        fake = spots.serving(scene)
        sets += [
            "runtime.mode=realtime",
            "runtime.realtime.perception_worker=false",
            "runtime.realtime.recorder_process=false",
            "spot.camera=body",
            f"spot.depth_sources=[{ZED_SOURCE}]",
            f"spot.hostname={fake.host}",
            f"spot.port={fake.port}",
            f"spot.ca_cert={fake.ca}",
            *SHARED_BOX_SETS,
        ]
    return TrialSpec(scene=scene, overrides=tuple(sets), robot=backend)


@pytest.mark.parametrize("policy", POLICIES)  # innermost: the two policies share one fake Spot per scene
@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
@pytest.mark.parametrize("backend", registered_backends())
def test_backend_policy_scene_builds_steps_and_tears_down(
    backend: str,
    policy: str,
    scene: Path,
    tiny_policy: Path,
    fake_spots: _FakeSpots,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if backend != "spot":
        fake_spots.close()  # the sim's and fake's trials run without a fake Spot's threads beside them
    spec = _spec(backend, policy, scene, tiny_policy, fake_spots, monkeypatch)  # a fake Spot starts here
    threads0 = {t.ident for t in threading.enumerate()}
    with Trial(spec) as trial:
        assert trial.session is not None
        assert (trial.judge is not None) == (backend == "sim")  # ground truth only where the backend has it
        summary = trial.run()
        sent = trial.session.control.commands_sent
    assert summary["robot"] == backend and "timed out" in (summary["failure"] or "")
    assert summary["sim_time_s"] >= 0.9 * STEP_S[backend]
    assert summary["rates"]["control"]["calls"] > 0
    assert sent > 0  # the policy commanded the robot
    if backend == "sim":
        assert [o["kind"] for o in summary["objects"]] == [o.kind.value for o in trial.scene.objects]  # type: ignore[union-attr]
    assert not mp.active_children()
    # (a _DummyThread is a foreign thread, e.g. gRPC's, that once ran Python: it stays listed)
    left = [
        t
        for t in threading.enumerate()
        if t.ident not in threads0
        and t.is_alive()
        and not isinstance(t, threading._DummyThread)
        and not t.name.startswith(OUTLIVING_THREADS)
    ]
    # name and target of each thread left (a flake in one full-suite run left an unnamed "_run")
    assert not left, [f"{t.name}: {_target_name(t)}" for t in left]
