"""Why no stance: run the planner's stance search on a scene's nominal layout (ground-truth
boxes), per object, direction and leg, and count each candidate's rejection reason.

    python diag_stance.py SCENE.yaml [--ahead A1,A2,...]
"""
import collections
import sys
from pathlib import Path


from pedipush.config import load_config, load_scene
from pedipush.planning import stance as st
from pedipush.planning.foot_path_worlds import straight_primitive, world_from_scene
from pedipush.world.objects import PushDirection

scene = load_scene(Path(sys.argv[1]))
if len(sys.argv) > 3 and sys.argv[2] == "--ahead":
    st.STANCE_AHEAD_OFFSETS_M = tuple(float(a) for a in sys.argv[3].split(","))
cfg = load_config().planning
pw = world_from_scene(scene)
ff = pw.foothold_free(cfg)
bf = st.body_clear_of(list(pw.boxes.values()), pw.staircase, pw.ground_z, 0.9)
for oid, o in zip(pw.boxes, scene.objects):
    for direction in (PushDirection.LEFT, PushDirection.RIGHT):
        prim = straight_primitive(pw, oid, direction, o.step)
        for leg in st.FRONT_LEGS:
            why = collections.Counter()
            try:
                seg = st.stance_for(prim, leg, pw.staircase, cfg, 0.0, None, None, None)
                ok_nochecks = f"{seg.length_m:.2f} m"
            except st.UnreachableError as e:
                ok_nochecks = "unreachable: " + e.reason[:60]
            try:
                seg = st.stance_for(prim, leg, pw.staircase, cfg, 0.0, ff, None, bf)
                res = f"OK {seg.length_m:.2f} m body ({seg.body.x:.2f},{seg.body.y:.2f},z{seg.body.z:.2f})"
            except st.UnreachableError as e:
                res = "FAIL " + e.reason[:120]
            print(f"obj{oid} {o.kind.value} step{o.step} {direction.value:5s} {leg} prim {prim.length_m:.2f} m ({prim.end_reason.value}) | no checks: {ok_nochecks} | {res}")

# detail: python diag_stance.py SCENE --detail OID DIR LEG
if "--detail" in sys.argv:
    k = sys.argv.index("--detail")
    oid, direction, leg = int(sys.argv[k + 1]), PushDirection(sys.argv[k + 2]), sys.argv[k + 3]
    o = scene.objects[oid - 1]
    prim = straight_primitive(pw, oid, direction, o.step)
    stairs = pw.staircase
    orig_stance_poses = st.stance_poses

    def spy(stairs_, xys, yaw, ground, cfg_):
        bodies = orig_stance_poses(stairs_, xys, yaw, ground, cfg_)
        for b in bodies:
            feet = [st.stance_rest_feet(f, [b], stairs_, cfg_, ground)[0] for f in st.FRONT_LEGS]
            fs = [ff(f) for f in feet]
            bs = bf(b)
            try:
                seg = st.reachable_segment(prim, leg, b, cfg_, 0.0, stairs=stairs_)
                r = f"reach {seg.length_m:.2f}"
            except st.UnreachableError as e:
                r = "unreach " + e.reason[:50]
            sx = stairs_.to_stair([[b.x, b.y, 0.0]])[0]
            fx = stairs_.to_stair([[f[0], f[1], f[2]] for f in feet])
            print(f"  body stair ({sx[0]:.2f},{sx[1]:+.2f}) z{b.z:.2f} | fl ({fx[0,0]:.2f},{fx[0,1]:+.2f}) {'ok' if fs[0] else 'BLOCK'} fr ({fx[1,0]:.2f},{fx[1,1]:+.2f}) {'ok' if fs[1] else 'BLOCK'} | body {'ok' if bs else 'TOUCH'} | {r}")
        return bodies

    st.stance_poses = spy
    try:
        st.stance_for(prim, leg, stairs, cfg, 0.0, None, None, None)
    except st.UnreachableError:
        pass
