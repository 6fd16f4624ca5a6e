"""The scene generator: deterministic, always valid, and its distribution covers the shipped scenes."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from pedipush.config import load_scene, shipped_scenes
from pedipush.eval.generator import (
    KINDS,
    ROBOT_START_X_M,
    SIDE_CLEARANCE_M,
    Distribution,
    achievable_gap_m,
    corridor_width_m,
    expect_climb,
    generate_scene,
    generate_scenes,
    widest_gap_m,
    write_scenes,
)
from pedipush.scene import ObjectKind, ObjectSpec, Scene, Sides, StaircaseSpec, object_footprint

DIST = Distribution()
N = 120  # scenes drawn for the coverage checks (≈ 1 s)


def _inside(value: float, rng: tuple[float, float], what: str) -> None:
    assert rng[0] - 1e-9 <= value <= rng[1] + 1e-9, f"{what}={value} outside {rng}"


def _scene_params(s: Scene) -> dict[str, float]:
    st = s.staircase
    return {
        "steps": st.steps,
        "rise_m": st.rise_m,
        "run_m": st.run_m,
        "width_m": st.width_m,
        "stair_yaw": st.origin[2],
        "stair_lateral": st.origin[1] - s.robot.start[1],
        "start_distance": st.origin[0] - s.robot.start[0],
        "robot_yaw": s.robot.start[2],
        "objects": len(s.objects),
    }


def _ranges() -> dict[str, tuple[float, float]]:
    return {
        "steps": DIST.steps,
        "rise_m": DIST.rise_m,
        "run_m": DIST.run_m,
        "width_m": DIST.width_m,
        "stair_yaw": (-DIST.stair_yaw_rad, DIST.stair_yaw_rad),
        "stair_lateral": (-DIST.stair_lateral_m, DIST.stair_lateral_m),
        "start_distance": DIST.start_distance_m,
        "robot_yaw": (-DIST.robot_yaw_rad, DIST.robot_yaw_rad),
        "objects": DIST.objects,
    }


def _object_params(o: ObjectSpec) -> dict[str, float]:
    along, lateral, height = o.dims
    out = {"height_m": height, "mass_kg": o.mass_kg, "friction": o.friction}
    if o.kind is ObjectKind.CAN:
        out["along_m"] = along / 2  # radius
    else:
        out["along_m"], out["lateral_m"] = along, lateral
    return out


@pytest.fixture(scope="module")
def sample() -> list[Scene]:
    return generate_scenes(N, 1_000_000)


def test_generation_is_deterministic_and_prefix_stable() -> None:
    a = generate_scenes(6, 4242)
    b = generate_scenes(6, 4242)
    assert [s.model_dump() for s in a] == [s.model_dump() for s in b]
    longer = generate_scenes(8, 4242)
    assert [s.model_dump() for s in longer[:6]] == [s.model_dump() for s in a]
    other = generate_scenes(6, 4243)
    assert [s.model_dump() for s in other] != [s.model_dump() for s in a]


def test_written_files_load_with_the_user_scene_loader(tmp_path: Path, sample: list[Scene]) -> None:
    paths = write_scenes(sample[:20], tmp_path)
    for p, s in zip(paths, sample[:20], strict=True):
        assert load_scene(p) == s


def test_every_generated_scene_respects_the_distribution(sample: list[Scene]) -> None:
    ranges = _ranges()
    for s in sample:
        for name, v in _scene_params(s).items():
            _inside(v, ranges[name], f"{s.name} {name}")
        assert s.robot.start[0] == ROBOT_START_X_M
        assert s.randomize.robot is not None, "generated scenes always randomise the plant"
        half = s.staircase.width_m / 2
        for o in s.objects:
            _inside(o.step, DIST.treads, f"{s.name} tread")
            r = KINDS[o.kind]
            p = _object_params(o)
            _inside(p["along_m"], r.along_m, f"{s.name} {o.kind.value} along")
            if "lateral_m" in p:
                _inside(p["lateral_m"], r.lateral_m, f"{s.name} {o.kind.value} lateral")
            _inside(p["height_m"], r.height_m, f"{s.name} {o.kind.value} height")
            _inside(p["mass_kg"], r.mass_kg, f"{s.name} {o.kind.value} mass")
            _inside(o.friction, DIST.friction, f"{s.name} friction")
            fp = object_footprint(o)
            assert fp[:, 1].max() <= half - SIDE_CLEARANCE_M + 1e-6, "touches the left wall/edge"
            assert fp[:, 1].min() >= -half + SIDE_CLEARANCE_M - 1e-6, "touches the right wall/edge"
        assert s.expect_climb == (achievable_gap_m(s.staircase, s.objects) >= corridor_width_m())
        assert achievable_gap_m(s.staircase, s.objects) <= widest_gap_m(s.staircase, s.objects) + 1e-9


def test_sample_spans_the_ranges(sample: list[Scene]) -> None:
    """The draws really cover the ranges (not one corner of them)."""
    ranges = _ranges()
    for name, (lo, hi) in ranges.items():
        values = [_scene_params(s)[name] for s in sample]
        span = hi - lo
        assert min(values) <= lo + 0.15 * span and max(values) >= hi - 0.15 * span, name
    assert {s.staircase.sides for s in sample} == set(Sides)
    assert {o.kind for s in sample for o in s.objects} == set(ObjectKind)
    assert {o.step for s in sample for o in s.objects} == {1, 2, 3}
    assert any(not s.expect_climb for s in sample), "some rock must block the corridor"
    assert sum(s.expect_climb for s in sample) > N // 2


@pytest.mark.parametrize("path", shipped_scenes(), ids=lambda p: p.stem)
def test_distribution_contains_every_shipped_scene(path: Path, sample: list[Scene]) -> None:
    shipped = load_scene(path)
    ranges = _ranges()
    gen = _scene_params_list(sample)
    for name, v in _scene_params(shipped).items():
        _inside(v, ranges[name], f"{path.name} {name}")
        lo, hi = min(gen[name]), max(gen[name])
        slack = 0.05 * (ranges[name][1] - ranges[name][0])  # the range's ends are reached only in the limit
        assert lo - slack <= v <= hi + slack, f"{path.name} {name}={v} outside the generated span {lo}..{hi}"
    assert shipped.staircase.sides in DIST.sides
    for o in shipped.objects:
        assert o.kind in DIST.kinds
        _inside(o.step, DIST.treads, f"{path.name} tread")
        r = KINDS[o.kind]
        p = _object_params(o)
        _inside(p["along_m"], r.along_m, f"{path.name} {o.kind.value} along")
        if "lateral_m" in p:
            _inside(p["lateral_m"], r.lateral_m, f"{path.name} {o.kind.value} lateral")
        _inside(p["height_m"], r.height_m, f"{path.name} {o.kind.value} height")
        _inside(p["mass_kg"], r.mass_kg, f"{path.name} {o.kind.value} mass")
        _inside(o.friction, DIST.friction, f"{path.name} friction")


@pytest.mark.parametrize("path", shipped_scenes(), ids=lambda p: p.stem)
def test_expect_climb_rule_matches_the_shipped_scenes(path: Path) -> None:
    shipped = load_scene(path)
    assert shipped.expect_climb == expect_climb(shipped.staircase, shipped.objects)


def _scene_params_list(sample: list[Scene]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for s in sample:
        for k, v in _scene_params(s).items():
            out.setdefault(k, []).append(v)
    return out


def test_kind_and_side_filters() -> None:
    dist = replace(DIST, kinds=(ObjectKind.CAN,), sides=(Sides.WALLED,))
    for i in range(10):
        s = generate_scene(7, i, dist)
        assert s.staircase.sides is Sides.WALLED
        assert {o.kind for o in s.objects} == {ObjectKind.CAN}


def test_cli_generate(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app, ["scenes", "generate", "--n", "3", "--seed", "1000000", "--out", str(tmp_path), "--kinds", "box,frame"]
    )
    assert res.exit_code == 0, res.output
    files = sorted(tmp_path.glob("*.yaml"))
    assert len(files) == 3
    kinds = {o.kind for f in files for o in load_scene(f).objects}
    assert kinds <= {ObjectKind.BOX, ObjectKind.FRAME}
    bad = CliRunner().invoke(
        app, ["scenes", "generate", "--n", "2", "--kinds", "box,sofa", "--out", str(tmp_path / "x")]
    )
    assert bad.exit_code == 2
    assert "sofa" in bad.output and "allowed" in bad.output
    assert "Traceback" not in bad.output


def _box(step: int, lateral: float, width: float, kind: ObjectKind = ObjectKind.BOX) -> ObjectSpec:
    return ObjectSpec(
        kind=kind,
        size_m=(0.2, width, 0.2),
        mass_kg=40.0 if kind is ObjectKind.ROCK else 1.0,
        step=step,
        lateral_m=lateral,
    )


def test_achievable_gap_pushes_objects_on_different_treads_to_one_side() -> None:
    # 1.1 m walled: 0.17 m on tread 1, 0.30 m on tread 2; to opposite walls 0.63 m, to one wall 0.80 m
    stairs = StaircaseSpec(steps=4, rise_m=0.17, run_m=0.3, width_m=1.1, sides=Sides.WALLED)
    objects = [_box(1, 0.10, 0.17), _box(2, -0.10, 0.30)]
    assert achievable_gap_m(stairs, objects) == pytest.approx(0.80)
    assert expect_climb(stairs, objects)


def test_achievable_gap_on_one_tread_objects_do_not_pass_each_other() -> None:
    # two 0.3 m boxes on one tread of a 0.9 m walled staircase: pushed apart they leave 0.30 m,
    # pushed to one wall (0.03 m apart) 0.27 m; one passing through the other would leave 0.60 m
    stairs = StaircaseSpec(steps=4, rise_m=0.17, run_m=0.3, width_m=0.9, sides=Sides.WALLED)
    objects = [_box(1, -0.16, 0.3), _box(1, 0.16, 0.3)]
    assert achievable_gap_m(stairs, objects) == pytest.approx(0.30)
    assert not expect_climb(stairs, objects)
    # on different treads both go to one wall: 0.9 - 0.3
    objects = [_box(1, -0.16, 0.3), _box(2, 0.16, 0.3)]
    assert achievable_gap_m(stairs, objects) == pytest.approx(0.60)


def test_achievable_gap_keeps_rocks_where_they_lie() -> None:
    stairs = StaircaseSpec(steps=4, rise_m=0.17, run_m=0.3, width_m=1.2, sides=Sides.OPEN)
    rock = _box(2, 0.0, 0.2, ObjectKind.ROCK)  # leaves 0.5 m each side: too narrow for 0.56 m
    assert achievable_gap_m(stairs, [rock]) == pytest.approx(0.5)
    assert not expect_climb(stairs, [rock, _box(1, 0.4, 0.1)])


def test_achievable_gap_an_object_cannot_pass_a_rock_on_its_tread() -> None:
    """gen-200-0027 (development seeds): a 0.41 m frame and a rock on one tread of a 1.18 m
    staircase. Pushed to the wall beyond the rock it would leave 0.77 m, but it cannot pass the
    rock: it stops 3 cm short of it, and every clearing leaves less than the robot's corridor."""
    stairs = StaircaseSpec(steps=4, rise_m=0.17, run_m=0.3, width_m=1.2, sides=Sides.WALLED)
    rock = _box(2, -0.35, 0.2, ObjectKind.ROCK)  # −0.45 … −0.25
    frame = _box(2, 0.2, 0.4)  # 0.0 … 0.4
    # to +y: 0.2 … 0.6, free −0.25 … 0.2 (0.45); to −y it stops at −0.22 … 0.18, free 0.18 … 0.6 (0.42)
    assert achievable_gap_m(stairs, [rock, frame]) == pytest.approx(0.45)
    assert not expect_climb(stairs, [rock, frame])
    # on the tread above, nothing stops it: to −y (−0.6 … −0.2) it leaves −0.2 … 0.6
    assert achievable_gap_m(stairs, [rock, _box(3, 0.2, 0.4)]) == pytest.approx(0.8)
