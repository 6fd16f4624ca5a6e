"""``pedipush eval`` end to end in the sim: the smoke preset's outputs, a killed campaign resumed, Ray.

The trials here are cut short with ``--set eval.trial_timeout_s=SHORT_SIM_S`` (sim seconds; each trial
then ends as a timeout after perceiving the stairs) so that the suite stays cheap on a shared 2-core
machine; the plumbing (isolated trial processes, per-trial files, resume, Ray, results.json, the
report) is the same as for full trials. The full smoke preset is ``pedipush eval --preset smoke``.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from cli.main import app
from pedipush.config import SCENES_DIR
from pedipush.eval.campaign import started_trials, validate_results

REPO = Path(__file__).resolve().parents[2]
SHORT_SIM_S = 2.0
SHORT = ["--set", f"eval.trial_timeout_s={SHORT_SIM_S}"]
OUTPUTS = ("results.json", "report.md", "success_rate.png", "prediction_error.png", "failures.png")
#: keys that differ between two runs of the same trial (timings, where the record went)
NONDETERMINISTIC = {"wall_time_s", "process_wall_time_s", "rates", "out_dir"}


#: a throwaway token for the test cluster (Ray's token authentication is on by default): the head,
#: the eval driver and its workers all get it from the environment, nothing is written to ~/.ray
RAY_TEST_TOKEN = secrets.token_hex(32)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["RAY_AUTH_TOKEN"] = RAY_TEST_TOKEN
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    env.setdefault("MUJOCO_GL", "egl")
    return env


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "from cli.main import app; app()", *args]


def _comparable(entry: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in entry.items() if k not in NONDETERMINISTIC}


def test_smoke_preset_writes_all_outputs_and_valid_results(tmp_path: Path) -> None:
    out = tmp_path / "smoke"
    res = CliRunner().invoke(app, ["eval", "--preset", "smoke", "--jobs", "2", "--out", str(out), *SHORT])
    assert res.exit_code == 0, res.output
    for name in OUTPUTS:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    results = json.loads((out / "results.json").read_text())
    validate_results(results)
    trials = results["trials"]
    assert len(trials) >= 4
    assert {t["mode"] for t in trials} == {"closed-loop", "open-loop"}
    kinds = {o["kind"] for t in trials for o in t["objects"]}
    assert len(kinds) >= 2, kinds
    assert set(results["summary"]) == {"closed-loop", "open-loop"}
    for per_kind in results["summary"].values():
        assert kinds == set(per_kind)
    # the short trials end at the sim timeout: one cause, counted per object and per trial
    for mode, causes in results["failure_causes"].items():
        n = sum(1 for t in trials if t["mode"] == mode)
        assert causes["timeout"]["trials"] == n
    assert "## Failure causes" in (out / "report.md").read_text()


def test_killed_eval_resumes_without_repeating_finished_trials(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    args = _cli(
        "eval", str(SCENES_DIR / "default.yaml"), "--trials", "2", "--mode", "closed-loop", "--out", str(out), *SHORT
    )
    proc = subprocess.Popen(args, env=_env(), cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 400
        while not list((out / "trials").glob("*.json")) if (out / "trials").is_dir() else True:
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
            assert time.monotonic() < deadline, "no trial finished in time"
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)  # killed midway: trial 1 is running now
        proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    first = sorted((out / "trials").glob("*.json"))
    assert len(first) == 1
    kept = {p.name: p.read_bytes() for p in first}
    # the stop reports over what finished (nothing is lost), marked partial
    partial = json.loads((out / "results.json").read_text())
    validate_results(partial)
    assert len(partial["trials"]) == 1 and partial["campaign"]["planned_trials"] == 2
    assert "**Partial**: 1 of the campaign's 2 trials had finished." in (out / "report.md").read_text()

    res = subprocess.run(
        _cli("eval", "--resume", str(out)), env=_env(), cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr
    assert "already done" in res.stderr
    files = sorted((out / "trials").glob("*.json"))
    assert len(files) == 2
    for name, data in kept.items():
        assert (out / "trials" / name).read_bytes() == data, f"{name} was run again"
    started = started_trials(out)
    for name in kept:
        assert started.count(Path(name).stem) == 1, started
    results = json.loads((out / "results.json").read_text())
    validate_results(results)
    assert [t["trial"] for t in results["trials"]] == [0, 1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture()
def ray_head() -> Any:
    """A Ray head on loopback with 2 CPUs, in its own process group (stopped after the test)."""
    pytest.importorskip("ray")
    ray_bin = Path(sys.executable).with_name("ray")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths have a length limit
    cmd = [
        str(ray_bin),
        "start",
        "--head",
        "--block",
        "--num-cpus=2",
        "--node-ip-address=127.0.0.1",
        f"--port={port}",
        "--include-dashboard=false",
        "--disable-usage-stats",
        f"--temp-dir={temp}",
    ]
    proc = subprocess.Popen(
        cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True, text=True
    )
    address = f"127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180
        assert proc.stdout is not None
        seen = []
        for line in proc.stdout:
            seen.append(line)
            if "block forever" in line:  # the head is up (ray start --block)
                break
            assert time.monotonic() < deadline, "".join(seen)
        assert proc.poll() is None, "".join(seen)
        yield address
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_ray_runs_the_same_trials_as_the_local_pool(tmp_path: Path, ray_head: str) -> None:
    common = [str(SCENES_DIR / "default.yaml"), "--trials", "2", "--mode", "closed-loop", *SHORT]
    local = subprocess.run(
        _cli("eval", *common, "--jobs", "2", "--out", str(tmp_path / "local")),
        env=_env(),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert local.returncode == 0, local.stderr
    ray = subprocess.run(
        _cli("eval", *common, "--ray", ray_head, "--out", str(tmp_path / "ray")),
        env=_env(),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert ray.returncode == 0, ray.stderr
    a = json.loads((tmp_path / "local" / "results.json").read_text())
    b = json.loads((tmp_path / "ray" / "results.json").read_text())
    validate_results(b)
    assert len(a["trials"]) == len(b["trials"]) == 2
    assert [_comparable(e) for e in a["trials"]] == [_comparable(e) for e in b["trials"]]
    assert a["summary"] == b["summary"]


def test_ray_missing_or_unreachable_is_a_clear_error(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app,
        [
            "eval",
            str(SCENES_DIR / "default.yaml"),
            "--out",
            str(tmp_path / "x"),
            "--ray",
            f"127.0.0.1:{_free_port()}",
            *SHORT,
        ],
    )
    assert res.exit_code == 2, res.output
    assert "--ray" in res.output and "Traceback" not in res.output
