"""Per-kind table of one or more campaigns' results.json summaries (success + Wilson, prediction
error paper's sense and vs ground truth, final tracking error). usage: paper_table.py NAME=results.json ..."""
import json, sys
rows = []
for spec in sys.argv[1:]:
    name, path = spec.split("=", 1)
    d = json.load(open(path))
    for mode, kinds in d["summary"].items():
        for k, v in sorted(kinds.items()):
            if not isinstance(v, dict) or "trials" not in v: continue
            f = lambda m: "–" if v[m]["mean"] is None else f"{v[m]['mean']:.3f}"
            lo, hi = v["success_ci95"]
            rows.append(f"| {name} | {mode} | {k} | {v['successes']}/{v['trials']} ({100*lo:.0f}–{100*hi:.0f} %) | {f('prediction_error_m')} | {f('ground_truth_error_m')} | {f('final_tracking_error_m')} |")
print("| run | mode | kind | success (Wilson 95 %) | prediction error (m, mean) | vs ground truth (m) | final tracking error (m) |\n|---|---|---|---|---|---|---|")
print("\n".join(rows))
