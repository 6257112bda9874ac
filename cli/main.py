"""The burnbake command line: parse, call one API function, turn its report into output.

Exit codes: 0 done, 1 the bake failed, 2 bad input or usage (burnbake.errors). Chatter and
progress go to stderr, data (--json, tables) to stdout. Every failure is one line on stderr.
"""

from __future__ import annotations

import json
import sys

import click

from burnbake import __version__
from burnbake.errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, BurnbakeError, InputError


def _err(message: str) -> None:
    click.echo(f"burnbake: {message}", err=True)


def _point(text: str):
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(v == v and abs(v) != float("inf") for v in values):
        raise InputError("--ignite", f"expected X,Y,Z (three finite numbers), got {text!r}")
    return values


class _Progress:
    """Progress lines a CI log can read: at most one every `every` seconds, and the last frame.

    Rates and the ETA are measured from the first frame on, so loading and compiling do not
    distort them.
    """

    def __init__(self, every: float = 2.0):
        self.every = every
        self.last = -1e9
        self.first = None  # (seconds, steps) when the first frame was out

    def __call__(self, done, total, steps, seconds):
        if self.first is None:
            self.first = (seconds, steps)
        if done != total and seconds - self.last < self.every:
            return
        self.last = seconds
        t0, s0 = self.first
        span = seconds - t0
        if done > 1 and span > 0:
            rate = f"{(steps - s0) / span:,.0f} steps/s"
            eta = f"ETA {(total - done) * span / (done - 1):.1f}s"
        else:
            rate, eta = "- steps/s", "ETA -"
        click.echo(f"burnbake: frame {done}/{total}  steps {steps}  {rate}  "
                   f"elapsed {seconds:.1f}s  {eta}", err=True)


class BurnbakeGroup(click.Group):
    """The click group whose main() maps every failure to one stderr line and an exit code."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        sys.exit(run(lambda: super(BurnbakeGroup, self).main(
            args=args, prog_name=prog_name or "burnbake", complete_var=complete_var,
            standalone_mode=False, **extra)))


@click.group(cls=BurnbakeGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="burnbake")
def cli():
    """Bake burning meshes into time-sampled USD caches."""


@cli.command()
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("--preset", "preset", default="wood", show_default=True,
              help="A built-in preset name (burnbake presets list) or a YAML file.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="The cache to write (.usdc); written whole or not at all.")
@click.option("--frames", default="1:240", show_default=True,
              help="START:END, inclusive; START is the state at t = 0.")
@click.option("--fps", default=24.0, show_default=True, type=float, help="Frames per second.")
@click.option("--substeps", default=None, type=int,
              help="Simulation steps per frame [default: the preset's].")
@click.option("--seed", default=0, show_default=True, type=int,
              help="Seed of every random draw (same seed, same cache).")
@click.option("--ignite", multiple=True, metavar="X,Y,Z",
              help="A heat source, snapped to the nearest vertex; repeatable "
                   "[default: the preset's sources, else the lowest vertex].")
@click.option("--set", "overrides", multiple=True, metavar="KEY.PATH=VALUE",
              help="Override a preset value, e.g. --set heat.spread_speed=0.2; repeatable.")
@click.option("--device", default="auto", show_default=True,
              type=click.Choice(["auto", "cpu", "cuda"]), help="Where the kernels run.")
@click.option("--up-axis", default="Y", show_default=True, type=click.Choice(["Y", "Z"]),
              help="The mesh's up axis (gravity points down it); written as the stage upAxis.")
@click.option("--meters-per-unit", default=1.0, show_default=True, type=float,
              help="The stage's metersPerUnit.")
@click.option("--crease-angle", default=None, type=float, metavar="DEGREES",
              help="Edges sharper than this keep hard normals [default: the preset's "
                   "look.crease_angle, 40].")
@click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")
@click.option("--json", "as_json", is_flag=True, help="Print the bake report as JSON on stdout.")
def bake(mesh, preset, output, frames, fps, substeps, seed, ignite, overrides, device, up_axis,
         meters_per_unit, crease_angle, quiet, as_json):
    """Burn MESH with a preset and write a USD cache."""
    from burnbake.baking import bake as run_bake

    points = [_point(p) for p in ignite]
    report = run_bake(
        mesh, output=output, preset=preset, frames=frames, fps=fps, substeps=substeps,
        seed=seed, ignite=points, overrides=overrides, device=device, up_axis=up_axis,
        meters_per_unit=meters_per_unit, progress=None if quiet else _Progress(), quiet=quiet,
        crease_angle=crease_angle,
    )
    for w in report.warnings:
        _err(f"warning: {w}")
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    elif not quiet:
        _err(
            f"wrote {report.output}: {report.end_frame - report.start_frame + 1} frames, "
            f"{report.vertices:,} vertices, {report.steps} steps at "
            f"{report.steps_per_second:,.0f} steps/s, {report.burnt_fraction:.0%} burnt, "
            f"{report.blocks_removed}/{report.blocks} blocks removed, {report.seconds:.1f}s"
        )


@cli.command()
@click.argument("cache", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
@click.option("--every", default=0, type=int,
              help="Table row every N frames [default: about 12 rows].")
def info(cache, as_json, every):
    """Summarise a cache: frames, counts, burn progress over time, metadata."""
    from burnbake.io.usd import read_cache_info

    ci = read_cache_info(cache)
    if as_json:
        click.echo(json.dumps(ci.to_json(), indent=2))
        return
    meta = ci.metadata.get("burnbake", ci.metadata)
    click.echo(f"{ci.path}")
    click.echo(f"  frames      {ci.start_frame}:{ci.end_frame} at {ci.fps:g} fps "
               f"({len(ci.frames)} sampled)")
    click.echo(f"  mesh        {ci.vertices:,} vertices, {ci.faces:,} triangles, "
               f"uv {'yes' if ci.has_uv else 'no'}")
    click.echo(f"  stage       upAxis {ci.up_axis}, metersPerUnit {ci.meters_per_unit:g}")
    for key in ("source", "preset", "preset_hash", "seed", "version", "inputs_hash"):
        if key in meta:
            click.echo(f"  {key:<11} {meta[key]}")
    click.echo(f"  topology    {ci.topology}")
    if ci.blocks:
        click.echo(f"  blocks      {ci.blocks:,} (/Burn/Blocks; removed ones are invisibleIds)")
    names = list(ci.state_fractions)
    # per-frame columns beside the vertex states: blocks removed, live particles
    extra = [(label, values) for label, values in (
        ("removed", ci.blocks_removed if ci.blocks else []),
        ("fire", ci.fire_live), ("smoke", ci.smoke_live)) if values]
    click.echo("  frame  " + "  ".join(f"{n:>8}" for n in names)
               + "".join(f"  {label:>8}" for label, _ in extra))
    step = every if every > 0 else max(1, len(ci.frames) // 12)
    rows = list(range(0, len(ci.frames), step))
    if rows[-1] != len(ci.frames) - 1:
        rows.append(len(ci.frames) - 1)
    for i in rows:
        cells = "  ".join(f"{ci.state_fractions[n][i]:>8.1%}" for n in names)
        cells += "".join(f"  {values[i]:>8,}" for _, values in extra)
        click.echo(f"  {ci.frames[i]:>5}  {cells}")


@cli.group()
def presets():
    """List the built-in presets or show one in full."""


@presets.command("list")
def presets_list():
    """The built-in presets, one a line."""
    from burnbake.preset import list_presets

    for name, description in list_presets():
        click.echo(f"{name:<10} {description}")


@presets.command("show")
@click.argument("name")
def presets_show(name):
    """The full resolved YAML of a preset (a built-in name or a file), defaults included."""
    from burnbake.preset import load_preset, preset_yaml

    click.echo(preset_yaml(load_preset(name)), nl=False)


@cli.command()
@click.option("--quick", is_flag=True, help="Smaller meshes and fewer repeats (a smoke run).")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON on stdout.")
@click.option("--models", default=None, type=click.Path(file_okay=False),
              help="Folder with bunny.ply [default: ../shared/models if present].")
def bench(quick, as_json, models):
    """Measure the kernels and a whole bake (steps/s, vertex-updates/s, ratios)."""
    from burnbake.bench import format_table, run_bench

    results = run_bench(quick=quick, models=models,
                        log=lambda m: click.echo(f"burnbake: {m}", err=True))
    if as_json:
        click.echo(json.dumps(results, indent=2))
    else:
        click.echo(format_table(results))


class Terminated(Exception):
    """SIGTERM arrived (a farm cancelling the job): unwind so the partial cache is removed."""


def _on_sigterm(signum, frame):
    raise Terminated()


def run(invoke) -> int:
    """Call ``invoke()``; one line on stderr for every failure; the exit code 0, 1 or 2."""
    import signal
    import threading

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _exit_code(invoke)
    finally:  # a host process calling main() (or CliRunner) gets its own handler back
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _exit_code(invoke) -> int:
    try:
        result = invoke()
    except click.exceptions.Exit as e:
        return e.exit_code
    except click.exceptions.Abort:  # click's form of KeyboardInterrupt (Ctrl-C, SIGINT)
        _err("interrupted; nothing was written")
        return EXIT_FAILED
    except click.ClickException as e:  # bad flags or arguments: one line, not click's usage block
        _err(e.format_message().replace("\n", " "))
        return EXIT_BAD_INPUT
    except InputError as e:
        _err(str(e))
        return EXIT_BAD_INPUT
    except BurnbakeError as e:
        _err(f"bake failed: {e}")
        return EXIT_FAILED
    except KeyboardInterrupt:
        _err("interrupted; nothing was written")
        return EXIT_FAILED
    except Terminated:
        _err("terminated; nothing was written")
        return EXIT_FAILED
    except Exception as e:  # an unexpected failure is still one line; BURNBAKE_DEBUG shows it all
        import os

        if os.environ.get("BURNBAKE_DEBUG"):
            raise
        _err(f"bake failed: {type(e).__name__}: {e}".replace("\n", " "))
        return EXIT_FAILED
    return result if isinstance(result, int) else EXIT_OK


def main(argv=None):
    """The console script: ``burnbake …``."""
    cli.main(args=argv, prog_name="burnbake")


if __name__ == "__main__":
    main()
