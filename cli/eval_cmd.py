"""``pedipush eval``: trials over scene files or a generated set, results.json, report and plots."""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from cli.common import ConfigOpt, SetOpt, console, fail, guarded, out

if TYPE_CHECKING:
    from pedipush.eval.campaign import Campaign, CampaignTrial


def _progress_text(tally: dict[str, list[int]]) -> str:
    """Success so far per mode."""
    return "  ".join(f"{m}: {ok}/{n} ok" for m, (ok, n) in tally.items()) or "…"


def _run_with_progress(out_dir: Path, campaign: Campaign, jobs: int, ray: str | None) -> list[dict[str, Any]]:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from pedipush.eval.campaign import finished_entries, run_campaign

    tally: dict[str, list[int]] = {}
    for t in campaign.trials:
        tally.setdefault(t.mode, [0, 0])
    resumed = len(finished_entries(out_dir, campaign))
    columns = (
        SpinnerColumn(),
        TextColumn("[bold]trials"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[tally]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=False) as progress:
        # the bar counts the trials run now (the ETA is their pace); the tally counts every trial
        task = progress.add_task("eval", total=len(campaign.trials) - resumed, tally=_progress_text(tally))

        def on_done(t: CampaignTrial, entry: dict[str, Any], from_disk: bool) -> None:
            tally[t.mode][1] += 1
            tally[t.mode][0] += int(bool(entry.get("success")))
            progress.update(task, advance=0 if from_disk else 1, tally=_progress_text(tally))
            if entry.get("failure") and not from_disk:
                progress.console.print(f"  {t.id}: {entry['failure']}", soft_wrap=True)

        entries = run_campaign(out_dir, campaign, jobs=jobs, ray_address=ray, on_done=on_done)
    if resumed:
        console.print(f"resumed: {resumed} trial(s) were already done and were not run again")
    return entries


def _print_summary(results: dict[str, Any], out_dir: Path) -> None:
    from rich.table import Table

    from pedipush.eval.report import KIND_LABELS

    table = Table(title="success per object kind (Wilson 95 %)")
    table.add_column("mode")
    table.add_column("object")
    table.add_column("success", justify="right")
    table.add_column("95 % CI", justify="right")
    table.add_column("prediction err [m]", justify="right")
    for mode, per in results["summary"].items():
        for kind, s in per.items():
            lo, hi = s["success_ci95"]
            pe = s["prediction_error_m"]
            table.add_row(
                mode,
                KIND_LABELS.get(kind, kind),
                f"{s['successes']}/{s['trials']}",
                f"{lo:.2f}–{hi:.2f}",
                "—" if pe["mean"] is None else f"{pe['mean']:.3f} ± {pe['std']:.3f} (n={pe['n']})",
            )
    out.print(table)
    for mode, t in results.get("trial_summary", {}).items():
        wall = t["wall_time_s"]["mean"]
        out.print(
            f"{mode}: {t['successes']}/{t['trials']} trials succeeded, {t['falls']} falls, "
            f"wall {wall if wall is not None else float('nan'):.1f} s / trial"
        )
    out.print(f"wrote {out_dir}/results.json, report.md, success_rate.png, prediction_error.png, failures.png")


def evaluate(
    scenes: Annotated[list[Path] | None, typer.Argument(help="Scene YAML files.")] = None,
    trials: Annotated[int, typer.Option("--trials", help="Trials per scene and mode.")] = 1,
    mode: Annotated[str, typer.Option("--mode", help="closed-loop | open-loop | both.")] = "both",
    seed: Annotated[
        int | None,
        typer.Option(
            "--seed",
            help="Scene files: base seed replacing each scene's (trial k: S + k). "
            "--generate: the set's seed (>= 1,000,000 for reported figures).",
        ),
    ] = None,
    out_dir: Annotated[Path | None, typer.Option("--out", help="Output directory (default runs/eval-<time>).")] = None,
    generate: Annotated[
        int | None, typer.Option("--generate", help="Run on N generated scenes (seed from --seed).")
    ] = None,
    kinds: Annotated[str | None, typer.Option("--kinds", help="--generate: object kinds, comma-separated.")] = None,
    sides: Annotated[str | None, typer.Option("--sides", help="--generate: staircase sides, comma-separated.")] = None,
    preset: Annotated[
        str | None, typer.Option("--preset", help="smoke | paper | distribution (scenes, trials, modes).")
    ] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Trial processes at a time.")] = 1,
    resume: Annotated[
        Path | None, typer.Option("--resume", help="Finish the campaign in DIR (finished trials are kept).")
    ] = None,
    ray: Annotated[
        str | None, typer.Option("--ray", help="Run the trials as Ray tasks on the cluster at ADDRESS.")
    ] = None,
    timeout_s: Annotated[
        float | None, typer.Option("--timeout-s", help="Wall-clock limit per trial process [s] (default 1800).")
    ] = None,
    record: Annotated[bool, typer.Option("--record", help="Keep each trial's run record under DIR/runs/.")] = False,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Evaluate the clutter-clearing loop in the sim: trials → results.json, report.md and plots."""
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler)  # kill → stop the trials cleanly
    try:
        _evaluate(
            scenes,
            trials,
            mode,
            seed,
            out_dir,
            generate,
            kinds,
            sides,
            preset,
            jobs,
            resume,
            ray,
            timeout_s,
            record,
            config,
            set_,
        )
    finally:
        signal.signal(signal.SIGTERM, previous)


def _evaluate(
    scenes: list[Path] | None,
    trials: int,
    mode: str,
    seed: int | None,
    out_dir: Path | None,
    generate: int | None,
    kinds: str | None,
    sides: str | None,
    preset: str | None,
    jobs: int,
    resume: Path | None,
    ray: str | None,
    timeout_s: float | None,
    record: bool,
    config: list[Path] | None,
    set_: list[str] | None,
) -> None:
    from dataclasses import replace

    from pedipush.config import ConfigError, load_config
    from pedipush.eval.campaign import (
        DEFAULT_TRIAL_WALL_TIMEOUT_S,
        CampaignError,
        build_campaign,
        finished_entries,
        generate_set,
        load_campaign,
        parse_modes,
        preset_scenes,
        save_campaign,
        write_outputs,
    )
    from pedipush.eval.generator import Distribution, GeneratorError, parse_choices
    from pedipush.scene import ObjectKind, Sides

    if resume is not None:
        if scenes or generate or preset:
            raise fail("--resume DIR takes its scenes from DIR/campaign.json; give no scenes, --generate or --preset")
        directory = resume
        campaign = load_campaign(directory)
        if timeout_s is not None:
            campaign = replace(campaign, timeout_s=timeout_s)
    else:
        given = sum(x is not None and x != [] for x in (scenes or None, generate, preset))
        if given != 1:
            raise fail("give exactly one of: scene files, --generate N, --preset NAME")
        directory = out_dir or Path("runs") / f"eval-{time.strftime('%Y%m%d-%H%M%S')}"
        if (directory / "campaign.json").exists():
            raise fail(f"{directory} already holds a campaign: use --resume {directory} or another --out")
        load_config(config or [], set_ or [])  # a bad --config/--set fails here, not in every trial
        try:
            if preset is not None:
                files, trials = preset_scenes(preset, directory)
            elif generate is not None:
                dist = replace(
                    Distribution(),
                    kinds=parse_choices(kinds, ObjectKind, "--kinds"),
                    sides=parse_choices(sides, Sides, "--sides"),
                )
                files = generate_set(directory, generate, seed if seed is not None else 0, dist)
            else:
                files = list(scenes or [])
        except GeneratorError as e:
            raise fail(str(e)) from None
        campaign = build_campaign(
            files,
            trials,
            parse_modes(mode),
            seed=seed if scenes else None,
            overrides=set_ or [],
            config_files=config or [],
            timeout_s=timeout_s or DEFAULT_TRIAL_WALL_TIMEOUT_S,
            record=record,
            preset=preset,
        )
        save_campaign(directory, campaign)
    console.print(
        f"eval: {len(campaign.trials)} trials → {directory}"
        + (f" (Ray at {ray})" if ray else f" ({jobs} job(s), {campaign.timeout_s:.0f} s wall limit each)")
    )
    try:
        entries = _run_with_progress(directory, campaign, jobs, ray)
    except CampaignError as e:
        raise fail(str(e)) from None
    except ConfigError:
        raise
    except KeyboardInterrupt:
        # nothing is lost: the finished trials are on disk; report over them, then stop (exit 130)
        done = list(finished_entries(directory, campaign).values())
        if done:
            write_outputs(directory, done, campaign)
            console.print(
                f"interrupted: report over the {len(done)} of {len(campaign.trials)} trials finished in "
                f"{directory} (partial); finish with: pedipush eval --resume {directory}"
            )
        raise
    results = write_outputs(directory, entries, campaign)
    _print_summary(results, directory)


def register(app: typer.Typer, bench_app: typer.Typer) -> None:
    app.command("eval")(guarded(evaluate))
