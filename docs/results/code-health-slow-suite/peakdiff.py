"""Run one trial at the tree on sys.path with histogram_peaks computing both rules; log where they differ."""
import sys, math, tempfile, traceback, collections
from pathlib import Path
import numpy as np
import pedipush.perception.stats as st
new = st.histogram_peaks
def old(values, bin_m, min_count, min_sep_m, weights=None):
    if len(values) == 0:
        return []
    lo, hi = float(values.min()), float(values.max())
    nb = max(math.ceil((hi - lo) / bin_m) + 1, 1)
    hist = np.bincount(((values - lo) / bin_m).astype(np.int64), weights=weights, minlength=nb)
    sm = np.convolve(hist, [0.25, 0.5, 0.25], mode="same")
    order = np.argsort(-sm); chosen = []; sep = max(round(min_sep_m / bin_m), 1)
    for b in order:
        if sm[b] < min_count: break
        if all(abs(int(b) - c) >= sep for c in chosen): chosen.append(int(b))
    return [lo + (b + 0.5) * bin_m for b in chosen]
calls = collections.Counter(); diffs = collections.Counter(); ex = {}
def both(values, bin_m, min_count, min_sep_m, weights=None):
    caller = sys._getframe(1).f_code.co_name
    a, b = old(values, bin_m, min_count, min_sep_m, weights), new(values, bin_m, min_count, min_sep_m, weights)
    calls[caller] += 1
    if sorted(np.round(a, 4)) != sorted(np.round(b, 4)) or (a[:1] != b[:1]):
        diffs[caller] += 1
        ex.setdefault(caller, []).append((np.round(a, 3).tolist(), np.round(b, 3).tolist()))
    return a if USE_OLD else b
USE_OLD = sys.argv[3] == "old"
import pedipush.perception.stairs.profile as pr, pedipush.perception.stairs.risers as ri, pedipush.perception.pipeline as pp
for m in (pr, ri, pp): m.histogram_peaks = both
from cli.run_cmd import run_sim
from pedipush.config import SCENES_DIR
scene, trial = sys.argv[1], int(sys.argv[2])
s = run_sim(SCENES_DIR / f"{scene}.yaml", None, [f"sim.trial={trial}"], Path(tempfile.mkdtemp()), None, show_progress=False, rerun=False)
print("RESULT", scene, trial, sys.argv[3], s["success"], [(o["kind"], o["outcome"]) for o in s["objects"]])
print("calls", dict(calls), "diffs", dict(diffs))
for k, v in ex.items():
    print(k, len(v), v[:6])
