"""train_policy end to end at toy scale: BC round → PPO iteration (rsl-rl) → export → load → resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cli.train_cmd import physics_factory
from hal.fake import default_state
from pedipush.config import load_config
from pedipush.control.learned import LearnedPedipulator
from pedipush.control.observation import ObservationBuilder
from pedipush.control.settings import LearnedSettings
from pedipush.control.training.pipeline import STATE_FILE, ship_policy, train_policy
from pedipush.control.training.presets import PRESETS

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_tiny_run_exports_loads_and_resumes(tmp_path: Path) -> None:
    cfg = load_config()

    physics = physics_factory(cfg)  # what train-policy builds

    base = PRESETS["cpu-small"]
    preset = base.model_copy(update={
        "env": base.env.model_copy(update={"num_envs": 2}),
        "bc": base.bc.model_copy(update={"rounds": 2, "steps_per_round": 8, "epochs": 2}),
        "ppo": base.ppo.model_copy(update={"iterations": 2, "steps_per_env": 8, "save_interval": 1}),
    })  # fmt: skip
    stages: set[str] = set()
    res = train_policy(preset, cfg, physics, tmp_path / "run", progress=lambda s, *a: stages.add(s.split()[0]))
    assert {"DAgger", "fitting", "PPO"} <= stages
    assert [r["samples"] for r in res.metrics["bc_rounds"]] == [16, 32]  # aggregated data set
    assert len(res.metrics["ppo"]) == 2
    assert list((tmp_path / "run" / "ppo").glob("events.out.tfevents.*"))  # TensorBoard scalars
    assert list((tmp_path / "run" / "bc").glob("events.out.tfevents.*"))
    builder = ObservationBuilder(cfg.control.height_scan)
    obs = builder.build(default_state(), foot_target_odom=[0.6, -0.2, 0.2], leg="fr")
    pt = LearnedPedipulator(LearnedSettings(policy_path=res.policy), cfg.robot, 187, 50.0)
    onnx = LearnedPedipulator(LearnedSettings(policy_path=res.onnx, sidecar_path=res.policy.with_suffix(".yaml")),
                              cfg.robot, 187, 50.0)  # fmt: skip
    a, b = pt.act(obs), onnx.act(obs)
    assert pt.guard_trips == 0 and onnx.guard_trips == 0
    np.testing.assert_allclose(a.position, b.position, atol=1e-4)
    # resume: the finished BC rounds and PPO iterations are not repeated, one more PPO iteration runs
    more = preset.model_copy(update={"ppo": preset.ppo.model_copy(update={"iterations": 3})})
    res2 = train_policy(more, cfg, physics, tmp_path / "run", resume=True)
    assert json.loads((tmp_path / "run" / STATE_FILE).read_text())["bc_rounds_done"] == 2
    assert [int(r["iteration"]) for r in res2.metrics["ppo"]] == [2]
    shipped = ship_policy(res2, tmp_path / "ship", "pedipush train-policy --preset cpu-small")
    for suffix in (".pt", ".onnx", ".yaml", ".training.yaml", ".metrics.json"):
        assert (tmp_path / "ship" / f"pedipulation{suffix}").is_file()
    assert LearnedPedipulator(LearnedSettings(policy_path=shipped), cfg.robot, 187).act(obs).is_finite()


def test_fit_weights_samples_by_phase_weight() -> None:
    """Two contradicting labels on one input: the weighted fit lands at their weighted mean."""
    from pedipush.control.training.bc import fit
    from pedipush.control.training.networks import make_actor

    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    p = PRESETS["cpu-small"]
    s = p.bc.model_copy(update={"epochs": 300, "batch_size": 64, "learning_rate": 3e-3})
    x = np.ones((64, 5), dtype=np.float32)
    y = np.zeros((64, 12), dtype=np.float32)
    y[:32] = 1.0
    w = np.where(np.arange(64) < 32, 3.0, 1.0).astype(np.float32)
    actor = make_actor(p, 5, 12)
    fit(actor, x, y, s, seed=0, w=w)
    from pedipush.control.training.networks import obs_dict

    with torch.inference_mode():
        out = actor(obs_dict(torch.from_numpy(x[:1]))).numpy()
    np.testing.assert_allclose(out, 0.75, atol=0.03)  # unweighted it would be 0.5


def test_ensemble_export_computes_the_members_mean_action(tmp_path: Path) -> None:
    """export_policy with several actors: both files give the mean of the members' actions; an
    exported TorchScript member loads back as an actor (actor_from_torchscript) unchanged."""
    import onnxruntime as ort
    import torch

    from pedipush.control.training.export import actor_from_torchscript, export_policy, make_sidecar
    from pedipush.control.training.networks import make_actor

    cfg, preset, obs_dim = load_config(), PRESETS["cpu-small"], 40
    sidecar = make_sidecar(preset, cfg.robot, 0, 50.0)
    torch.manual_seed(0)
    actors = [make_actor(preset, obs_dim, 12).eval() for _ in range(3)]
    for k, a in enumerate(actors):  # distinct input statistics per member
        a.obs_normalizer.update(torch.randn(256, obs_dim) * (k + 1) + k)
    single = [export_policy(a, sidecar, tmp_path / f"m{k}")["torchscript"] for k, a in enumerate(actors)]
    files = export_policy(actors, sidecar, tmp_path / "ens")
    x = torch.randn(8, obs_dim)
    members = torch.stack([torch.jit.load(str(p))(x) for p in single]).detach()
    want = members.mean(0).numpy()
    assert float(members.std(0).mean()) > 1e-3  # the members really differ
    np.testing.assert_allclose(torch.jit.load(str(files["torchscript"]))(x).detach().numpy(), want, atol=1e-6)
    sess = ort.InferenceSession(str(files["onnx"]), providers=["CPUExecutionProvider"])
    np.testing.assert_allclose(sess.run(None, {"obs": x.numpy()})[0], want, atol=1e-5)
    back = actor_from_torchscript(single[1], preset, obs_dim, 12)
    again = export_policy(back, sidecar, tmp_path / "back")["torchscript"]
    np.testing.assert_allclose(torch.jit.load(str(again))(x).detach().numpy(), members[1].numpy(), atol=1e-6)
