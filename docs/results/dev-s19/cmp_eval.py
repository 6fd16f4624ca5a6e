import json, sys
from pedipush.eval.metrics import failure_table, wilson_interval
runs = {n: {t["scene"]: t for t in json.load(open(p))["trials"]} for n, p in (a.split("=") for a in sys.argv[1:])}
common = sorted(set.intersection(*(set(r) for r in runs.values())))
print(f"{len(common)} scenes in every run\n\n| run | trials | objects | falls | Wilson 95 % |\n|---|---|---|---|---|")
tabs = {}
for n, r in runs.items():
    es = [r[s] for s in common]; ok = sum(e["success"] for e in es); objs = [o for e in es for o in e["objects"]]
    lo, hi = wilson_interval(ok, len(es))
    print(f"| {n} | {ok}/{len(es)} | {sum(o['success'] for o in objs)}/{len(objs)} | {sum(e['falls'] for e in es)} | {100*lo:.0f}–{100*hi:.0f} % |")
    tabs[n] = failure_table(es)
print("\n| kind | " + " | ".join(runs) + " |\n|---|" + "---|" * len(runs))
kinds = sorted({o["kind"] for r in runs.values() for s in common for o in r[s]["objects"]})
for k in kinds:
    cells = []
    for n, r in runs.items():
        os_ = [o for s in common for o in r[s]["objects"] if o["kind"] == k]
        ok = sum(o["success"] for o in os_); lo, hi = wilson_interval(ok, len(os_))
        cells.append(f"{ok}/{len(os_)} ({100*lo:.0f}–{100*hi:.0f} %)")
    print(f"| {k} | " + " | ".join(cells) + " |")
causes = list(dict.fromkeys(c for t in tabs.values() for c in t))
print("\n| cause (trials) | " + " | ".join(runs) + " |\n|---|" + "---|" * len(runs))
for c in causes:
    print(f"| {c} | " + " | ".join(str(tabs[n].get(c, {}).get("trials", 0)) for n in runs) + " |")
a, b = list(runs)[:2]
print(f"\nTrials that changed ({a} → {b}):")
for s in common:
    if runs[a][s]["success"] != runs[b][s]["success"] or runs[a][s]["falls"] != runs[b][s]["falls"]:
        print(f"- {s}: {runs[a][s]['success']} → {runs[b][s]['success']}, falls {runs[a][s]['falls']} → {runs[b][s]['falls']}")
