"""Re-judge trials of results.json files with the generator's current expect_climb (movable objects
counted): success = every object's success, climbed == expect_climb, no failure."""
import json, sys
from pathlib import Path
import yaml
from pedipush.scene import Scene
from pedipush.eval.generator import expect_climb
scenes_dir = Path(sys.argv[1])
for f in sys.argv[2:]:
    r = json.load(open(f)); n = ok_old = ok_new = 0; flips = []
    for t in r["trials"]:
        sc = Scene.model_validate(yaml.safe_load((scenes_dir / f"{t['scene']}.yaml").read_text()))
        exp = expect_climb(sc.staircase, sc.objects)
        new = all(o["success"] for o in t["objects"] if o["outcome"] != "unknown") and t["climbed"] == exp and not t.get("failure")
        n += 1; ok_old += bool(t["success"]); ok_new += bool(new)
        if exp != t["expect_climb"] or bool(new) != bool(t["success"]): flips.append((t["scene"], t["expect_climb"], exp, t["success"], new))
    print(f, n, "old", ok_old, "new", ok_new); [print("   ", x) for x in flips]
