"""``pedipush check``, ``pedipush fake-spot serve`` and ``pedipush bench spot-stream``."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer

from cli.common import EXIT_BACKEND, ConfigOpt, JsonOpt, SetOpt, console, guarded, out, print_json

fake_app = typer.Typer(help="A fake Spot (gRPC, real API) backed by the simulation.", no_args_is_help=True)

HostOpt = Annotated[str | None, typer.Option("--hostname", help="Robot address (default: spot.hostname).")]
PortOpt = Annotated[int | None, typer.Option("--port", help="Secure channel port (default 443).")]
CaOpt = Annotated[Path | None, typer.Option("--ca-cert", help="Robot CA certificate (PEM).")]


def _options(
    hostname: str | None,
    port: int | None,
    ca_cert: Path | None,
    take_lease: bool,
    config: list[Path] | None,
    sets: list[str] | None,
):
    from drivers.spot.session import SessionOptions
    from hal.errors import BackendError
    from pedipush.config import load_config

    spot = load_config(config or [], sets or []).spot
    host = hostname or spot.hostname
    if not host:
        raise BackendError("no robot address: pass --hostname or set spot.hostname")
    return SessionOptions(
        hostname=host,
        port=port or spot.port,
        ca_cert=ca_cert or spot.ca_cert,
        take_lease=take_lease or spot.take_lease,
        use_existing_estop=spot.use_existing_estop,
    )


@guarded
def check(
    hostname: HostOpt = None,
    port: PortOpt = None,
    ca_cert: CaOpt = None,
    take_lease: Annotated[bool, typer.Option("--take-lease", help="A run would take the lease.")] = False,
    json_out: JsonOpt = False,
    config: ConfigOpt = None,
    sets: SetOpt = None,
) -> None:
    """Connect to a Spot without moving it; exit non-zero with the reasons when a run is blocked."""
    from drivers.spot.check import run_check

    opts = _options(hostname, port, ca_cert, take_lease, config, sets)
    with console.status(f"checking {opts.hostname}…"):
        rep = run_check(opts)
    if json_out:
        print_json(rep.as_json())
    else:
        from rich.table import Table

        t = Table(title=f"Spot check: {rep.hostname}", show_header=False)
        for k, v in rep.as_json().items():
            if k != "blockers":
                t.add_row(k, f"{v:.4f}" if isinstance(v, float) else str(v))
        out.print(t)
        for b in rep.blockers:
            console.print(f"[bold red]blocks a run:[/] {b}", soft_wrap=True)
        if not rep.blockers:
            out.print("ready: nothing blocks a run")
    if rep.blockers:
        raise typer.Exit(EXIT_BACKEND)


@fake_app.command("serve")
@guarded
def serve(
    scene: Annotated[Path | None, typer.Option("--scene", help="Scene YAML (default: scripted fake robot).")] = None,
    port: Annotated[int, typer.Option("--port", help="Port on 127.0.0.1 (0 = any).")] = 0,
    ca_dir: Annotated[Path | None, typer.Option("--ca-dir", help="Where to write the CA PEM.")] = None,
    licence: Annotated[
        list[str] | None,
        typer.Option(
            "--licence",
            help="A licensed feature code (repeat; default: joint-level control). "
            "'none' for a licence without features.",
        ),
    ] = None,
    arm: Annotated[bool, typer.Option("--arm", help="Report 19 joints (legs + a stowed arm).")] = False,
) -> None:
    """Serve a fake Spot on 127.0.0.1 until Ctrl-C (credentials: the BOSDYN_CLIENT_* variables)."""
    import secrets
    import threading

    from drivers.spot.session import PASSWORD_ENV, USER_ENV
    from pedipush.config import load_scene
    from sim_backend.fake_spot.core import DEFAULT_LICENSED_FEATURES
    from sim_backend.fake_spot.server import (
        DEFAULT_USERNAME,
        FAKE_SWITCH_INTERVAL_S,
        FakeSpotServer,
        open_plant,
    )

    features = DEFAULT_LICENSED_FEATURES if not licence else tuple(f for f in licence if f != "none")
    if scene is not None:
        load_scene(scene)
    user = os.environ.get(USER_ENV) or DEFAULT_USERNAME
    password = os.environ.get(PASSWORD_ENV, "")
    generated = not password
    password = password or secrets.token_urlsafe(12)
    server = FakeSpotServer(
        open_plant(scene),
        password=password,
        username=user,
        port=port,
        cert_dir=ca_dir,
        licensed_features=features,
        arm=arm,
    )
    sys.setswitchinterval(FAKE_SWITCH_INTERVAL_S)  # this process serves the fake only
    addr = server.start()
    out.print(
        f"fake Spot on {addr.host}:{addr.port}  CA: {addr.ca_path}  licence: "
        f"{', '.join(features) or 'no features'}{'  (arm: 19 joints)' if arm else ''}"
    )
    out.print(f"  pedipush check --hostname {addr.host} --port {addr.port} --ca-cert {addr.ca_path}")
    if generated:  # a throw-away password for the fake only, shown so a client can use it
        out.print(f"  export {USER_ENV}={user} {PASSWORD_ENV}={password}")
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


def bench_stream(
    seconds: Annotated[float, typer.Option("--seconds", min=1.0)] = 30.0,
    rate_hz: Annotated[float, typer.Option("--rate", min=10.0, max=1000.0)] = 333.0,
    scene: Annotated[Path | None, typer.Option("--scene", help="Back the fake by the sim.")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Joint-stream round trip through the fake Spot: sustained rate and latency (user_command_key)."""
    from cli.bench.spot_stream import run_stream_bench

    with console.status(f"streaming joint commands for {seconds:.0f} s…"):
        figures = run_stream_bench(seconds, rate_hz, scene)
    if json_out:
        print_json(figures)
    else:
        for k, v in figures.items():
            out.print(f"{k:>28}: {v:.2f}" if isinstance(v, float) else f"{k:>28}: {v}")
        out.print("(shared CPU: figures are pessimistic; latency = send → robot reports the key)")


def register(app: typer.Typer, bench_app: typer.Typer) -> None:
    app.command("check")(check)
    app.add_typer(fake_app, name="fake-spot")
    bench_app.command("spot-stream")(bench_stream)
