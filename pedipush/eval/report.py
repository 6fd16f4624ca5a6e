"""The evaluation report: report.md (the paper's tables next to ours, failure causes) and plots."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pedipush.eval.metrics import FAILURE_CAUSES, modes_of, trial_cause

log = logging.getLogger(__name__)

#: the paper's object names for our kinds (REFERENCE.md: box, paint can, weighted crate, metal frame)
KIND_LABELS = {
    "box": "box",
    "can": "paint can",
    "crate": "weighted crate",
    "frame": "metal frame",
    "rock": "rock (static check)",
}
KIND_ORDER = ("box", "can", "crate", "frame", "rock")
#: the paper's success rates (closed loop, open loop); only these two are published
PAPER_SUCCESS: dict[str, tuple[float, float]] = {"can": (0.85, 0.35), "frame": (0.75, 0.25)}
#: the paper's prediction errors in m, ((mean, std) closed loop, (mean, std) open loop)
PAPER_PREDICTION_M: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "box": ((0.09, 0.04), (0.26, 0.33)),
    "can": ((0.09, 0.03), (0.19, 0.14)),
    "frame": ((0.15, 0.13), (0.23, 0.17)),
    "crate": ((0.03, 0.02), (0.33, 0.14)),
}
MODE_COLORS = {"closed-loop": "#1f77b4", "open-loop": "#ff7f0e"}
PAPER_MODE = {"closed-loop": 0, "open-loop": 1}
#: failed trials listed one by one in report.md (the rest are counted)
MAX_LISTED_FAILURES = 60
FIG_DPI = 130


def _kinds(summary: dict[str, Any]) -> list[str]:
    seen = {k for per in summary.values() for k in per}
    return [k for k in KIND_ORDER if k in seen] + sorted(seen - set(KIND_ORDER))


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.0f} %"


def _ms(d: dict[str, Any] | None, unit_scale: float = 1.0, nd: int = 2) -> str:
    if not d or d.get("mean") is None:
        return "—"
    return f"{d['mean'] * unit_scale:.{nd}f} ± {d['std'] * unit_scale:.{nd}f}"


def _ours_success(s: dict[str, Any] | None) -> str:
    if not s or not s.get("trials"):
        return "—"
    lo, hi = s["success_ci95"]
    return f"{_pct(s['success_rate'])} ({s['successes']}/{s['trials']}; {100 * lo:.0f}–{100 * hi:.0f})"


def render_markdown(results: dict[str, Any], title: str = "pedipush evaluation") -> str:
    """report.md text from a results.json object."""
    summary: dict[str, Any] = results["summary"]
    trials: list[dict[str, Any]] = results["trials"]
    modes = modes_of(trials) or ["closed-loop", "open-loop"]
    kinds = _kinds(summary)
    meta = results.get("campaign", {})
    lines = [f"# {title}", ""]
    seeds = [t["seed"] for t in trials if t.get("seed") is not None]
    seed_note = ""
    if seeds:
        rng = "evaluation" if min(seeds) >= 1_000_000 else "development" if max(seeds) < 1_000_000 else "mixed"
        seed_note = f", seeds {min(seeds)}–{max(seeds)} ({rng} range)"
    lines.append(
        f"{len(trials)} trials on {len({t['scene'] for t in trials})} scenes, modes: {', '.join(modes)}"
        f"{seed_note}" + (f", preset `{meta['preset']}`" if meta.get("preset") else "") + "."
    )
    planned = meta.get("planned_trials")
    if planned is not None and planned > len(trials):
        lines += ["", f"**Partial**: {len(trials)} of the campaign's {planned} trials had finished."]
    lines += [
        "",
        "Closed loop = proprioceptive prediction (the method); open loop = the object predicted at "
        "the primitive's end (the paper's baseline). Paper = Sriganesh et al. 2025 on hardware "
        "(40 trials, 4 staircases); ours = simulation, so the numbers compare designs, not robots.",
        "",
    ]

    lines += ["## Success rate per object kind", "", "Ours: rate (successes/objects; Wilson 95 % interval in %).", ""]
    head = (
        "| object | "
        + " | ".join(f"paper {m}" for m in modes)
        + " | "
        + " | ".join(f"pedipush {m}" for m in modes)
        + " |"
    )
    lines += [head, "|" + "---|" * (1 + 2 * len(modes))]
    for k in kinds:
        paper = [
            _pct(PAPER_SUCCESS[k][PAPER_MODE[m]]) if k in PAPER_SUCCESS and m in PAPER_MODE else "—" for m in modes
        ]
        ours = [_ours_success(summary.get(m, {}).get(k)) for m in modes]
        lines.append(f"| {KIND_LABELS.get(k, k)} | " + " | ".join(paper + ours) + " |")

    lines += [
        "",
        "## Prediction error per object kind",
        "",
        "Metres, mean ± std over pushes: the predicted box centre at the end of a push vs the next "
        "visual update (the paper's measure); *vs truth*: the same prediction vs the true object "
        "centre (only the sim has it). n = pushes.",
        "",
    ]
    cols = [f"paper {m}" for m in modes] + [f"pedipush {m}" for m in modes] + [f"vs truth {m}" for m in modes]
    lines += ["| object | " + " | ".join(cols) + " |", "|" + "---|" * (1 + len(cols))]
    for k in kinds:
        row = []
        for m in modes:
            p = PAPER_PREDICTION_M.get(k)
            row.append(f"{p[PAPER_MODE[m]][0]:.2f} ± {p[PAPER_MODE[m]][1]:.2f}" if p and m in PAPER_MODE else "—")
        for key in ("prediction_error_m", "ground_truth_error_m"):
            for m in modes:
                d = summary.get(m, {}).get(k, {}).get(key)
                row.append(f"{_ms(d)} (n={d['n']})" if d and d.get("n") else "—")
        lines.append(f"| {KIND_LABELS.get(k, k)} | " + " | ".join(row) + " |")

    ts = results.get("trial_summary", {})
    lines += [
        "",
        "## Trials",
        "",
        "| mode | trials | success | climbed | falls | pushes / trial | retries / object | identity kept "
        "| wall s / trial | sim s / trial |",
        "|" + "---|" * 10,
    ]
    for m in modes:
        t = ts.get(m)
        if not t:
            continue
        lines.append(
            f"| {m} | {t['trials']} | {_pct(t['success_rate'])} ({t['successes']}) | {t['climbed']} | {t['falls']} "
            f"| {_ms(t['pushes_per_trial'], nd=1)} | {_ms(t['retries_per_object'], nd=1)} "
            f"| {_pct(t['identity_kept_rate'])} | {_ms(t['wall_time_s'], nd=0)} | {_ms(t['sim_time_s'], nd=0)} |"
        )

    causes = results.get("failure_causes", {})
    lines += [
        "",
        "## Failure causes",
        "",
        "Each failed object and each failed trial counted once, under one cause (see the README's list).",
        "",
    ]
    present = [c for c in FAILURE_CAUSES if any(c in causes.get(m, {}) for m in modes)]
    if not present:
        lines.append("No failures.")
    else:
        cols = [f"{m} objects" for m in modes] + [f"{m} trials" for m in modes]
        lines += ["| cause | " + " | ".join(cols) + " |", "|" + "---|" * (1 + len(cols))]
        for c in present:
            vals = [str(causes.get(m, {}).get(c, {}).get("objects", 0)) for m in modes]
            vals += [str(causes.get(m, {}).get(c, {}).get("trials", 0)) for m in modes]
            lines.append(f"| {c} | " + " | ".join(vals) + " |")
    failed = [t for t in trials if not t.get("success")]
    if failed:
        lines += ["", "## Failed trials", ""]
        for t in failed[:MAX_LISTED_FAILURES]:
            why = (
                t.get("failure")
                or "; ".join(
                    f"#{o['index']} {o['kind']} {o['outcome']}: {o.get('executor_reason') or '-'}"
                    for o in t.get("objects", [])
                    if not o.get("success")
                )
                or (
                    "did not climb, though a corridor was expected"
                    if not t.get("climbed")
                    else "climbed, though no corridor was expected"
                )
            )
            lines.append(
                f"- `{t['scene']}` {t['mode']} trial {t['trial']} (seed {t.get('seed')}): **{trial_cause(t)}** — {why}"
            )
        if len(failed) > MAX_LISTED_FAILURES:
            lines.append(f"- … and {len(failed) - MAX_LISTED_FAILURES} more (results.json)")
    return "\n".join(lines) + "\n"


def _figure(width: float, height: float) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(width, height), dpi=FIG_DPI)
    ax.spines[["top", "right"]].set_visible(False)
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)
    return fig, ax


def _save(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_success(results: dict[str, Any], path: Path) -> None:
    """Bars of success rate per kind for both modes, Wilson 95 % intervals, paper values as markers."""
    summary = results["summary"]
    kinds = _kinds(summary)
    modes = modes_of(results["trials"]) or list(MODE_COLORS)
    fig, ax = _figure(max(7.0, 1.5 * len(kinds) + 2), 4.2)
    width = 0.8 / max(1, len(modes))
    xs = range(len(kinds))
    paper_labelled = False
    for j, m in enumerate(modes):
        off = (j - (len(modes) - 1) / 2) * width
        for i, k in enumerate(kinds):
            s = summary.get(m, {}).get(k)
            if not s or not s["trials"]:
                continue
            rate = s["success_rate"]
            lo, hi = s["success_ci95"]
            ax.bar(
                i + off,
                rate,
                width * 0.92,
                color=MODE_COLORS.get(m, "grey"),
                label=f"pedipush {m}"
                if i == next(ii for ii, kk in enumerate(kinds) if summary.get(m, {}).get(kk))
                else None,
            )
            ax.errorbar(i + off, rate, yerr=[[rate - lo], [hi - rate]], color="black", capsize=4, lw=1)
            ax.text(
                i + off,
                -0.015,
                f"{s['successes']}/{s['trials']}",
                ha="center",
                va="top",
                fontsize=8,
                color=MODE_COLORS.get(m, "grey"),
            )
            if k in PAPER_SUCCESS and m in PAPER_MODE:
                ax.scatter(
                    i + off,
                    PAPER_SUCCESS[k][PAPER_MODE[m]],
                    marker="D",
                    s=40,
                    color="black",
                    zorder=5,
                    label=None if paper_labelled else "paper (hardware)",
                )
                paper_labelled = True
    ax.set_xticks(list(xs), [KIND_LABELS.get(k, k) for k in kinds])
    ax.tick_params(axis="x", pad=14, length=0)  # room for the successes/objects counts under the bars
    ax.set_ylim(0, 1.08)
    ax.set_ylabel("success rate (95 % Wilson interval)")
    ax.set_title("Success per object kind")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, frameon=False, fontsize=9)
    _save(fig, path)


def plot_prediction(results: dict[str, Any], path: Path) -> None:
    """Prediction error mean ± std per kind for both modes, the paper's values as markers."""
    summary = results["summary"]
    kinds = [k for k in _kinds(summary) if k != "rock"] or _kinds(summary)
    modes = modes_of(results["trials"]) or list(MODE_COLORS)
    fig, ax = _figure(max(7.5, 1.5 * len(kinds) + 2), 4.2)
    width = 0.8 / max(1, len(modes))
    labelled: set[str] = set()
    for j, m in enumerate(modes):
        off = (j - (len(modes) - 1) / 2) * width
        for i, k in enumerate(kinds):
            d = summary.get(m, {}).get(k, {}).get("prediction_error_m")
            if d and d.get("n"):
                lab = f"pedipush {m}" if m not in labelled else None
                labelled.add(m)
                ax.bar(i + off, d["mean"], width * 0.92, color=MODE_COLORS.get(m, "grey"), label=lab)
                low = min(d["std"], d["mean"])  # an error is never below zero: clip the bar there
                ax.errorbar(i + off, d["mean"], yerr=[[low], [d["std"]]], color="black", capsize=4, lw=1)
                ax.text(
                    i + off,
                    0,
                    f"n={d['n']}",
                    ha="center",
                    va="top",
                    fontsize=8,
                    color=MODE_COLORS.get(m, "grey"),
                    transform=ax.get_xaxis_transform(),
                )
            p = PAPER_PREDICTION_M.get(k)
            if p and m in PAPER_MODE:
                mean, std = p[PAPER_MODE[m]]
                lab = "paper (hardware) mean ± std" if "paper" not in labelled else None
                labelled.add("paper")
                ax.errorbar(
                    i + off + width * 0.28,
                    mean,
                    yerr=[[min(std, mean)], [std]],
                    fmt="D",
                    ms=5,
                    color="black",
                    ecolor="dimgray",
                    capsize=3,
                    lw=1,
                    label=lab,
                    zorder=5,
                )
    ax.set_xticks(list(range(len(kinds))), [KIND_LABELS.get(k, k) for k in kinds])
    ax.tick_params(axis="x", pad=14, length=0)  # room for the push counts under the bars
    ax.set_ylim(bottom=0)
    ax.set_ylabel("prediction error [m]\n(predicted centre vs next visual update)")
    ax.set_title("Prediction error per object kind (mean ± std)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, frameon=False, fontsize=9)
    _save(fig, path)


def plot_failures(results: dict[str, Any], path: Path) -> None:
    """Horizontal bars: failed objects per cause, both modes side by side."""
    causes = results.get("failure_causes", {})
    modes = modes_of(results["trials"]) or list(MODE_COLORS)
    present = [c for c in FAILURE_CAUSES if any(c in causes.get(m, {}) for m in modes)]
    fig_h = max(2.8, 0.45 * len(present) + 1.9)
    fig, ax = _figure(7.0, fig_h)
    ax.grid(axis="y", alpha=0)
    ax.grid(axis="x", alpha=0.3)
    if not present:
        ax.text(0.5, 0.5, "no failures", ha="center", va="center", transform=ax.transAxes, fontsize=14)
        ax.set_yticks([])
        ax.set_xticks([])
    else:
        h = 0.8 / max(1, len(modes))
        for j, m in enumerate(modes):
            vals = [causes.get(m, {}).get(c, {}).get("objects", 0) for c in present]
            ys = [i + (j - (len(modes) - 1) / 2) * h for i in range(len(present))]
            ax.barh(ys, vals, h * 0.92, color=MODE_COLORS.get(m, "grey"), label=m)
            for y, v in zip(ys, vals, strict=True):
                if v:
                    ax.text(v, y, f" {v}", va="center", fontsize=8)
        ax.set_yticks(list(range(len(present))), present)
        ax.invert_yaxis()
        ax.set_xlabel("failed objects")
        ax.xaxis.get_major_locator().set_params(integer=True)
        most = max(causes.get(m, {}).get(c, {}).get("objects", 0) for m in modes for c in present)
        ax.set_xlim(0, max(1, most) * 1.1)
        # just under the x label: ~0.6 in below the axes, whatever the figure's height
        below = -0.6 / max(1.0, fig_h - 1.3)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, below), ncol=len(modes), frameon=False, fontsize=9)
    ax.set_title("Failure causes")
    _save(fig, path)


def write_report(results: dict[str, Any], out_dir: Path) -> Sequence[Path]:
    """Write report.md, success_rate.png, prediction_error.png and failures.png into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    md = out_dir / "report.md"
    md.write_text(render_markdown(results))
    paths = [md, out_dir / "success_rate.png", out_dir / "prediction_error.png", out_dir / "failures.png"]
    plot_success(results, paths[1])
    plot_prediction(results, paths[2])
    plot_failures(results, paths[3])
    log.info("report written to %s", out_dir)
    return paths
