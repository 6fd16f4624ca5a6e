"""``pedipush perceive``: file formats, JSON shape, PNG, one-line errors with exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from synthetic_stairs import box_on, cloud, staircase
from typer.testing import CliRunner

from cli.main import app

runner = CliRunner()


@pytest.fixture(scope="module")
def frame():  # type: ignore[no-untyped-def]
    st = staircase(yaw=0.1)
    return cloud(st, (box_on(st, 1, 0.1, (0.2, 0.25, 0.2)),))


def test_json_shape_from_npz_and_png(tmp_path: Path, frame) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "c.npz"
    np.savez(f, points=frame.points, sensor_pose=frame.sensor_pose)
    png = tmp_path / "v.png"
    res = runner.invoke(app, ["perceive", str(f), "--json", "--png", str(png)])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert set(out) == {"staircases", "objects", "timing_ms"}
    (st,) = out["staircases"]
    assert set(st) == {"origin", "yaw_rad", "rise_m", "run_m", "width_m", "steps_seen", "sides"}
    assert abs(st["rise_m"] - 0.18) < 0.01 and st["sides"] == "open"
    (obj,) = out["objects"]
    assert set(obj) == {"id", "center", "size", "yaw_rad", "movability", "primitives"}
    assert obj["movability"] == "movable" and {p["direction"] for p in obj["primitives"]} == {"left", "right"}
    assert set(obj["primitives"][0]) == {"direction", "start", "end_center"}
    assert set(out["timing_ms"]) == {"total", "stairs", "clutter", "primitives"}
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("suffix", [".ply", ".pcd", ".npy"])
def test_other_formats_and_summary(tmp_path: Path, frame, suffix: str) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / f"c{suffix}"
    if suffix == ".npy":
        np.save(f, frame.points)
    else:
        pc = o3d.geometry.PointCloud()
        pc.points = o3d.utility.Vector3dVector(frame.points)
        o3d.io.write_point_cloud(str(f), pc)
    res = runner.invoke(app, ["perceive", str(f)])
    assert res.exit_code == 0, res.output
    assert "staircase: origin" in res.stdout and "object 1" in res.stdout


def test_bad_inputs_exit_2(tmp_path: Path) -> None:
    np.save(tmp_path / "wrong.npy", np.zeros((10, 4)))
    np.save(tmp_path / "empty.npy", np.zeros((0, 3)))
    np.save(tmp_path / "nan.npy", np.full((100, 3), np.nan))
    (tmp_path / "x.txt").write_text("1 2 3")
    cases = {
        "missing.npy": "no such file",
        "wrong.npy": "(N, 3)",
        "empty.npy": "empty",
        "nan.npy": "all NaN",
        "x.txt": "unsupported",
    }
    for name, msg in cases.items():
        res = runner.invoke(app, ["perceive", str(tmp_path / name)])
        assert res.exit_code == 2, (name, res.output)
        assert msg in res.output and "Traceback" not in res.output
        assert len(res.output.strip().splitlines()) <= 2
    assert runner.invoke(app, ["perceive"]).exit_code == 2
    assert runner.invoke(app, ["perceive", "--scene", str(tmp_path / "none.yaml")]).exit_code == 2


def test_no_staircase_is_reported_not_an_error(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    np.save(tmp_path / "flat.npy", np.column_stack([rng.uniform(0, 3, 5000), rng.uniform(-1, 1, 5000), np.zeros(5000)]))
    res = runner.invoke(app, ["perceive", str(tmp_path / "flat.npy"), "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["staircases"] == []


def test_scene_render(tmp_path: Path) -> None:
    scene = Path(__file__).resolve().parents[3] / "configs" / "scenes" / "default.yaml"
    res = runner.invoke(app, ["perceive", "--scene", str(scene), "--at", "0.3,0.0,0.0", "--json"])
    assert res.exit_code == 0, res.output
    assert "timing_ms" in json.loads(res.stdout)
    assert runner.invoke(app, ["perceive", "--scene", str(scene), "--at", "1,2"]).exit_code == 2


def test_bench_perception_reports_wall_and_cpu_time() -> None:
    res = runner.invoke(app, ["bench", "perception", "--frames", "3", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["frames"] == 3 and out["points_per_frame"] > 100_000  # a 640×360 frame
    assert set(out["stages_p50_ms"]) == {"preprocess", "stairs", "clutter", "primitives"}
    assert 0 < out["cpu_p50_ms"] <= out["cpu_p99_ms"] and 0 < out["total_p50_ms"] <= out["total_p99_ms"]
    assert out["objects_per_frame"] == 2  # walled-box-can: the box and the can
