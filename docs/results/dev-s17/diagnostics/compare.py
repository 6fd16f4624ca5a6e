"""Before/after on the same layouts: trials, objects, falls, and the failure-cause table, with every
trial re-judged by the generator's current expect_climb (movable objects counted).
usage: compare.py SCENES_DIR... -- NAME=results.json[,results.json] ..."""
import json, sys, copy
from pathlib import Path
import yaml
from pedipush.scene import Scene
from pedipush.eval.generator import expect_climb
from pedipush.eval.metrics import failure_table, wilson_interval
args = sys.argv[1:]; k = args.index("--"); dirs = [Path(a) for a in args[:k]]
def scene(name):
    for d in dirs:
        p = d / f"{name}.yaml"
        if p.exists(): return Scene.model_validate(yaml.safe_load(p.read_text()))
    raise FileNotFoundError(name)
runs = {}
for spec in args[k + 1:]:
    name, files = spec.split("=", 1); entries = []
    for f in files.split(","):
        trials = json.load(open(f))["trials"] if f.endswith(".json") else [json.load(open(q)) for q in sorted(Path(f, "trials").glob("*.json"))]
        for t in trials:
            t = copy.deepcopy(t); sc = scene(t["scene"])
            t["expect_climb"] = expect_climb(sc.staircase, sc.objects)
            t["success"] = bool(all(o["success"] for o in t["objects"]) and t["climbed"] == t["expect_climb"] and not t.get("failure"))
            entries.append(t)
    runs[name] = {t["scene"]: t for t in entries}
common = sorted(set.intersection(*(set(r) for r in runs.values())))
print(f"{len(common)} layouts in every run\n")
print("| run | trials | objects | falls | trials Wilson 95 % |\n|---|---|---|---|---|")
tables = {}
for name, r in runs.items():
    es = [r[s] for s in common]
    ok = sum(e["success"] for e in es); objs = [o for e in es for o in e["objects"]]
    lo, hi = wilson_interval(ok, len(es))
    print(f"| {name} | {ok}/{len(es)} | {sum(o['success'] for o in objs)}/{len(objs)} | {sum(e['falls'] for e in es)} | {100*lo:.0f}–{100*hi:.0f} % |")
    tables[name] = failure_table(es)
causes = [c for c in dict.fromkeys(c for t in tables.values() for c in t)]
names = list(runs)
print("\n| cause | " + " | ".join(f"{n} objects" for n in names) + " | " + " | ".join(f"{n} trials" for n in names) + " |")
print("|---|" + "---|" * (2 * len(names)))
for c in causes:
    print(f"| {c} | " + " | ".join(str(tables[n].get(c, {}).get("objects", 0)) for n in names) + " | " + " | ".join(str(tables[n].get(c, {}).get("trials", 0)) for n in names) + " |")
if len(names) == 2:
    a, b = names; print(f"\nTrials that changed ({a} → {b}):")
    for s in common:
        if runs[a][s]["success"] != runs[b][s]["success"] or runs[a][s]["falls"] != runs[b][s]["falls"]:
            print(f"- {s}: {runs[a][s]['success']} → {runs[b][s]['success']}, falls {runs[a][s]['falls']} → {runs[b][s]['falls']}")
