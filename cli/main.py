"""The burnbake command line: parse, call one API function, turn its report into output.

Exit codes: 0 done, 1 the bake failed, 2 bad input or usage, 130 / 143 cancelled by SIGINT /
SIGTERM (burnbake.base.errors). Chatter and
progress go to stderr, data (--json, tables) to stdout. Every failure is one line on stderr.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys

import click

from burnbake import __version__
from burnbake.base import interrupt
from burnbake.base.errors import (EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, BurnbakeError, InputError,
                                  TargetBusy)


def _err(message: str) -> None:
    one_line = message.replace("\r", "\\r").replace("\n", "\\n")  # whatever a name held
    click.echo(f"burnbake: {one_line}", err=True)


def _point(text: str):
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(v == v and abs(v) != float("inf") for v in values):
        raise InputError("--ignite", f"expected X,Y,Z (three finite numbers), got {text!r}")
    return values


def _primvar_list(text: str) -> list[str]:
    """--primvars NAME,...|none → the names, each one the cache can hold."""
    from burnbake.inputs.preset.schema import MESH_PRIMVARS

    names = [n.strip() for n in text.split(",") if n.strip()]
    if names == ["none"]:
        return []
    bad = [n for n in names if n not in MESH_PRIMVARS]
    if bad or not names:
        got = f"'{bad[0]}'" if bad else "nothing"
        raise InputError("--primvars", f"expected some of {', '.join(MESH_PRIMVARS)} (comma-"
                                       f"separated) or none, got {got}")
    return names


_THREADS_OPTION = click.option(
    "--threads", type=int, default=None, metavar="N",
    help="Threads for the kernels [default: BURNBAKE_THREADS, else the CPUs this process may "
         "use (affinity and cgroup quota)].")


def _threads(threads):
    """Resolve --threads / BURNBAKE_THREADS and size numba's pool before numba is imported
    (burnbake.base.threads); the count for the API call."""
    from burnbake.base.threads import prepare_environment, resolve_threads

    n = resolve_threads(threads, warn=lambda line: _err(f"warning: {line}"))
    prepare_environment(n)
    return n


class BurnbakeGroup(click.Group):
    """The click group whose main() maps every failure to one stderr line and an exit code."""

    def format_commands(self, ctx, formatter):
        """Each command's summary whole (its docstring's first sentence), not click's 45
        characters cut at a word with '...'."""
        rows = [(name, cmd.get_short_help_str(limit=1_000))
                for name, cmd in ((n, self.get_command(ctx, n)) for n in self.list_commands(ctx))
                if cmd is not None and not cmd.hidden]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        sys.exit(run(lambda: super(BurnbakeGroup, self).main(
            args=args, prog_name=prog_name or "burnbake", complete_var=complete_var,
            standalone_mode=False, **extra)))


@click.group(cls=BurnbakeGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="burnbake")
def cli():
    """Bake burning meshes into time-sampled USD caches."""


@cli.command()
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("--preset", "preset", default="wood", show_default=True,
              help="A built-in preset name (burnbake presets list) or a YAML file.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="The cache to write: .usdc or .usd (a crate), .usda (text); written "
                   "whole or not at all.")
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
              type=click.Choice(["auto", "cpu", "cuda"]),
              help="Where the kernels run: auto takes a usable CUDA GPU, else the CPU.")
@click.option("--up-axis", default="Y", show_default=True, type=click.Choice(["Y", "Z"]),
              help="The mesh's up axis (gravity points down it); written as the stage upAxis.")
@click.option("--meters-per-unit", default=1.0, show_default=True, type=float,
              help="The stage's metersPerUnit.")
@click.option("--primvars", default=None, metavar="NAME,...",
              help="The mesh's per-vertex primvars to write: some of displayColor, "
                   "burn:emission, burn:temperature, burn:char, burn:state, or none "
                   "[default: the preset's cache.primvars, all].")
@click.option("--particles", "particle_schema", default=None,
              type=click.Choice(["instancer", "points", "both"]),
              help="Write fire and smoke as PointInstancers, as Points of the live particles, "
                   "or both [default: the preset's particles.schema, both].")
@click.option("--crease-angle", default=None, type=float, metavar="DEGREES",
              help="Edges sharper than this keep hard normals [default: the preset's "
                   "look.crease_angle, 40].")
@click.option("--wait/--no-wait", default=False, show_default=True,
              help="When another bake is writing the same output: wait for it to finish, or "
                   "fail at once (exit 1) naming it.")
@click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")
@click.option("--json", "as_json", is_flag=True, help="Print the bake report as JSON on stdout.")
@_THREADS_OPTION
def bake(mesh, preset, output, frames, fps, substeps, seed, ignite, overrides, device, up_axis,
         meters_per_unit, primvars, particle_schema, crease_angle, wait, quiet, as_json, threads):
    """Burn MESH with a preset and write a USD cache."""
    threads = _threads(threads)
    if not wait:  # another bake writes it: say so at once, before the bake's imports and loads
        from burnbake.outputs.usd.target import refuse_if_busy, removed_lines

        removed = refuse_if_busy(output)
        for line in () if quiet else removed_lines(removed):
            _err(line)
    from burnbake.run.bake import bake as run_bake
    from burnbake.cli.progress import BakeProgress

    points = [_point(p) for p in ignite]
    if primvars is not None:  # the flags are --set overrides, checked here to name the flag
        overrides = (*overrides, f"cache.primvars={json.dumps(_primvar_list(primvars))}")
    if particle_schema is not None:
        overrides = (*overrides, f"particles.schema={particle_schema}")
    display = None if quiet else BakeProgress()  # phases, frames, rates on stderr
    with display or contextlib.nullcontext():
        report = run_bake(
            mesh, output=output, preset=preset, frames=frames, fps=fps, substeps=substeps,
            seed=seed, ignite=points, overrides=overrides, device=device, up_axis=up_axis,
            meters_per_unit=meters_per_unit, progress=display, quiet=quiet, wait=wait,
            crease_angle=crease_angle,
            threads=threads,
        )
    for w in report.warnings:
        _err(f"warning: {w}")
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    elif not quiet:
        blocks = f", {report.blocks_removed}/{report.blocks} blocks removed" if report.blocks else ""
        kernels = "compiled" if report.compiled else "loaded"
        _err(
            f"wrote {report.output}: {report.end_frame - report.start_frame + 1} frames, "
            f"{_vertex_counts(report.vertices, report.output_vertices)}, {report.steps} steps "
            f"at {report.steps_per_second:,.0f} steps/s (the simulation alone; kernels "
            f"{kernels} in {report.compile_seconds:.1f}s), {report.burnt_fraction:.0%} burnt"
            f"{blocks}, {report.seconds:.1f}s"
        )


def _vertex_counts(welded: int | None, written: int) -> str:
    """What bake and info both say of the mesh: welded vertices and the points written (more
    where constant topology splits vertices between blocks)."""
    if welded is None or welded == written:
        return f"{written:,} vertices"
    return f"{welded:,} welded vertices written as {written:,} points (split where blocks meet)"


def _megabytes(n: int) -> str:
    return f"{n / 1e6:.2f} MB"


@cli.command()
@click.argument("cache", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
@click.option("--every", default=0, type=int,
              help="Table row every N frames [default: about 12 rows].")
def info(cache, as_json, every):
    """Summarise a cache: frames, vertex counts, size a frame, burn progress over time,
    metadata."""
    from burnbake.outputs.usd import read_cache_info

    ci = read_cache_info(cache)
    if as_json:
        click.echo(json.dumps(ci.to_json(), indent=2))
        return
    meta = ci.metadata.get("burnbake", ci.metadata)
    click.echo(f"{ci.path}")
    click.echo(f"  frames      {ci.start_frame}:{ci.end_frame} at {ci.fps:g} fps "
               f"({len(ci.frames)} sampled)")
    welded = meta.get("vertices") if isinstance(meta, dict) else None
    click.echo(f"  mesh        {_vertex_counts(welded, ci.vertices)}, {ci.faces:,} triangles, "
               f"uv {'yes' if ci.has_uv else 'no'}")
    if ci.frames:
        per_frame = ", ".join(f"{name} {_megabytes(n)}" for name, n in ci.frame_bytes.items())
        click.echo(f"  size        {_megabytes(ci.file_bytes)} on disk, "
                   f"{_megabytes(ci.file_bytes // len(ci.frames))} a frame; arrays at frame "
                   f"{ci.sample_frame}: {per_frame}")
    if ci.particle_schema:
        click.echo(f"  particles   {ci.particle_schema} ("
                   + {"instancer": "/Burn/Fire, /Burn/Smoke",
                      "points": "/Burn/FirePoints, /Burn/SmokePoints",
                      "both": "Points render, instancers proxy"}[ci.particle_schema] + ")")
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


@cli.command()
@click.argument("path", type=click.Path())
@click.option("--dry-run", "-n", is_flag=True, help="List what would be removed; remove nothing.")
def clean(path, dry_run):
    """Remove the temporaries and locks that killed bakes left under PATH (a folder tree).

    A file whose bake still runs (its lock is held, or its process is alive) is kept.
    """
    import pathlib

    from burnbake.outputs.usd.target import clean_tree, size_text

    if not pathlib.Path(path).exists():
        raise InputError(path, "no such file or folder")
    try:
        found = clean_tree(path, dry_run=dry_run)
    except OSError as e:  # a read-only mount: no lock to take, nothing removable ("bake failed")
        where = f" ({e.filename})" if e.filename else ""
        _err(f"{path}: clean stopped: {e.strerror or e}{where} (--dry-run lists what it "
             "would remove, writing nothing)")
        return EXIT_FAILED
    verb = "would remove" if dry_run else "removed"
    for r in found:
        click.echo(f"{verb if r.removed else 'kept'} {r.path}  ({size_text(r.size)}, {r.reason})")
    gone = [r for r in found if r.removed]
    kept = len(found) - len(gone)
    click.echo(f"{verb} {len(gone)} file{'s' * (len(gone) != 1)} "
               f"({size_text(sum(r.size for r in gone))})"
               + (f"; kept {kept}" if kept else "") + f" under {path}")


class _FrameProgress:
    """Preview progress: at most one line every `every` seconds, and the last frame."""

    def __init__(self, every: float = 2.0):
        self.every = every
        self.last = -1e9
        self.first = None  # seconds when the first frame was out (compiling is before it)

    def __call__(self, done, total, seconds):
        if self.first is None:
            self.first = seconds
        if done != total and seconds - self.last < self.every:
            return
        self.last = seconds
        span = seconds - self.first
        rate = f"{(done - 1) / span:.1f} fps" if done > 1 and span > 0 else "- fps"
        eta = f"ETA {(total - done) * span / (done - 1):.1f}s" if done > 1 else "ETA -"
        click.echo(f"burnbake: frame {done}/{total}  {rate}  elapsed {seconds:.1f}s  {eta}",
                   err=True)


@cli.command()
@click.argument("cache", type=click.Path(dir_okay=False))
@click.option("--output", "-o", required=True, metavar="PATTERN",
              help="Image names with a '#' run for the frame number, e.g. "
                   "'preview/turntable.####.exr' (.exr or .png); each written whole or not at all.")
@click.option("--frames", default=None, metavar="FRAMESPEC",
              help="START:END[xSTRIDE] (inclusive), or a comma-separated list of them "
                   "[default: every frame of the cache].")
@click.option("--size", default="512x512", show_default=True, metavar="WxH",
              help="Image size in pixels.")
@click.option("--turns", default=1.0, show_default=True, type=float,
              help="Turns of the auto camera about the up axis over the frames.")
@click.option("--elevation", default=20.0, show_default=True, type=float,
              help="The auto camera's height above the horizon (degrees).")
@click.option("--camera", default="auto", show_default=True, metavar="auto|PRIM",
              help="'auto' (a turntable framing the animation, see --framing) or the path of "
                   "a UsdGeom.Camera in the cache.")
@click.option("--layers", default="mesh,fire,smoke", show_default=True,
              help="What to draw: any of mesh, fire, smoke, comma-separated.")
@click.option("--framing", default="object", show_default=True,
              type=click.Choice(["object", "all"]),
              help="What the auto camera keeps in view at every frame: the object (the mesh "
                   "and its flames; smoke may rise out of the frame) or all the layers show.")
@click.option("--ground/--no-ground", default=True, show_default=True,
              help="A ground disc at the rest floor, receiving the key light's shadow.")
@click.option("--format", "fmt", default=None, type=click.Choice(["exr", "png"]),
              help="exr (half RGBA + float Z + heat, linear HDR) or png (tone-mapped sRGB) "
                   "[default: the output's suffix].")
@click.option("--contact-sheet", default=None, type=click.Path(dir_okay=False),
              help="Also write one PNG grid of the frames, each labelled with its number.")
@click.option("--device", default="auto", show_default=True, type=click.Choice(["auto", "cpu"]),
              help="Where the renderer runs.")
@_THREADS_OPTION
@click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")
@click.option("--json", "as_json", is_flag=True, help="Print the preview report as JSON on stdout.")
def preview(cache, output, frames, size, turns, elevation, camera, layers, framing, ground,
            fmt, contact_sheet, device, threads, quiet, as_json):
    """Render CACHE (a burnbake .usdc) to turntable EXR or PNG frames and a contact sheet."""
    from burnbake.preview import preview as run_preview

    threads = _threads(threads)
    try:  # a first run says it compiles (preview.api, once the cache and flags pass)
        report = run_preview(cache, output=output, frames=frames, size=size, turns=turns,
                             elevation=elevation, camera=camera, layers=layers, framing=framing,
                             ground=ground, format=fmt, contact_sheet=contact_sheet, device=device,
                             progress=None if quiet else _FrameProgress(), quiet=quiet,
                             threads=threads)
    except InputError:
        raise
    except BurnbakeError as e:
        _err(f"preview failed: {e}")
        return EXIT_FAILED
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    elif not quiet:
        sheet = f", sheet {report.contact_sheet}" if report.contact_sheet else ""
        _err(f"wrote {len(report.files)} {report.format} frames {report.output}{sheet}: "
             f"{report.width}x{report.height}, {report.ms_per_frame:.1f} ms a frame "
             f"({report.frames_per_second:.1f} fps), {report.seconds:.1f}s")


@cli.group()
def presets():
    """List the built-in presets or show one in full."""


@presets.command("list")
@click.option("--json", "as_json", is_flag=True, help="Print the list as JSON on stdout.")
def presets_list(as_json):
    """Every preset a name reaches, one a line: name, where it comes from, description.

    The folders of BURNBAKE_PRESET_PATH are searched first, in order, then the built-ins; a
    preset hidden by an earlier one of the same name says so."""
    from burnbake.inputs.preset.loading import preset_catalog, preset_folders

    for folder in preset_folders():
        if not folder.is_dir():
            _err(f"warning: BURNBAKE_PRESET_PATH: {folder}: no such folder")
    catalog = preset_catalog()
    if as_json:
        click.echo(json.dumps(catalog, indent=2))
        return
    rows = [(e["name"], e["source"] + (f" (hidden by {e['hidden_by']})" if e["hidden_by"] else ""),
             e["description"]) for e in catalog]
    width = max(len(n) for n, _, _ in rows)
    where = max(len(w) for _, w, _ in rows)
    for name, source, description in rows:
        click.echo(f"{name:<{width}}  {source:<{where}}  {description}")


@presets.command("show")
@click.argument("name")
def presets_show(name):
    """The full resolved YAML of a preset (a built-in name or a file), defaults included."""
    from burnbake.inputs.preset import load_preset, preset_yaml

    click.echo(preset_yaml(load_preset(name)), nl=False)


@cli.command()
@click.option("--quick", is_flag=True, help="Smaller meshes and fewer repeats (a smoke run).")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON on stdout.")
@click.option("--models", default=None, type=click.Path(file_okay=False),
              help="Folder with bunny.ply [default: ../shared/models if present].")
@click.option("--device", default="cpu", show_default=True,
              type=click.Choice(["cpu", "cuda", "all"]),
              help="Measure the CPU, the CUDA backend, or both side by side.")
def bench(quick, as_json, models, device):
    """Measure the kernels and a whole bake (steps/s, vertex-updates/s, ratios)."""
    _threads(None)  # numba's pool: the threads table runs 1..N
    from burnbake.tools.bench import format_table, run_bench

    results = run_bench(quick=quick, models=models, device=device,
                        log=lambda m: click.echo(f"burnbake: {m}", err=True))
    if as_json:
        click.echo(json.dumps(results, indent=2))
    else:
        click.echo(format_table(results))


@cli.command()
@click.option("-q", "--quiet", is_flag=True, help="No progress on stderr.")
@click.option("--json", "as_json", is_flag=True, help="Print what ran and its seconds as JSON.")
@_THREADS_OPTION
def warmup(quiet, as_json, threads):
    """Compile (or load) every kernel a bake and a preview use, into numba's cache
    (NUMBA_CACHE_DIR when set): run once when building a CI image or a farm node."""
    count = _threads(threads)
    from burnbake.run.warmup import warmup as run_warmup

    report = run_warmup(log=None if quiet else _err, threads=count)
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    elif not quiet:
        _err(f"warmup: done in {report.seconds:.1f} s; numba's cache: {report.cache_dir}")


@cli.command()
@click.argument("first", type=click.Path(dir_okay=False))
@click.argument("second", type=click.Path(dir_okay=False))
@click.option("--tolerance", default=1e-5, show_default=True, type=float,
              help="Largest float difference: times the diagonal D for lengths, as is for the "
                   "rest; integers, states and ids must be equal.")
def compare(first, second, tolerance):
    """Compare two caches sample by sample (a CPU and a CUDA bake); exit 1 if they differ."""
    from burnbake.outputs.usd.compare import compare_caches

    result = compare_caches(first, second, tolerance)
    worst = max(result.worst.values(), default=0.0)
    for line in result.differences[:20]:
        click.echo(line)
    if result.same:
        _err(f"same: {result.samples:,} samples, largest float difference {worst:.3g} "
             f"(D for lengths)")
        return EXIT_OK
    count = len(result.differences)
    _err(f"differ: {count} attribute{'s' * (count != 1)} ({result.samples:,} samples compared)")
    return EXIT_FAILED


@cli.command()
@click.argument("manifest", type=click.Path(dir_okay=False))
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, metavar="N",
              help="Jobs baked at once, each in its own worker process [default: the CPUs "
                   "divided by --threads, at most one a job].")
@click.option("--threads", type=int, default=None, metavar="N",
              help="Threads per job [default: BURNBAKE_THREADS, else the CPUs this process may "
                   "use divided by --jobs].")
@click.option("--output-root", type=click.Path(file_okay=False), default=None,
              help="Refuse outputs outside this folder [default: the manifest's folder].")
@click.option("--force", is_flag=True, help="Bake every job, up to date or not.")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the JSON report (per job: status, seconds, frames, output, key, "
                   "error) here.")
@click.option("--junit", type=click.Path(dir_okay=False), default=None,
              help="Write a JUnit XML file here: one testcase per job.")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
              help="Send the jobs to this Dask scheduler instead of local worker processes "
                   "(pip install 'burnbake[farm]').")
@click.option("--quiet", "-q", is_flag=True, help="Only the summary line on stderr.")
@click.option("--dry-run", "-n", is_flag=True,
              help="Check the manifest, its meshes and presets, print the plan (each job: to "
                   "bake, up to date, or its error); bake nothing.")
def batch(manifest, jobs, threads, output_root, force, report, junit, scheduler, quiet,
          dry_run):
    """Bake every job of MANIFEST (YAML) whose cache is not up to date.

    Exit 0: every job baked or up to date; 1: a job failed (the others still ran); 2: the
    manifest is bad (nothing baked), or with --dry-run a job's mesh is missing or unreadable.
    """
    from burnbake.run.batch import run_batch

    if dry_run:
        from burnbake.run.batch import dry_run as plan_batch

        planned = plan_batch(manifest, output_root=output_root, force=force)
        for line in planned.lines():
            click.echo(line)
        _err(planned.summary())
        return planned.exit_code

    try:
        result = run_batch(manifest, jobs=jobs, threads=threads, output_root=output_root,
                           force=force, scheduler=scheduler, report=report, junit=junit,
                           log=None if quiet else lambda line: _err(line))
    except (KeyboardInterrupt, interrupt.Interrupted):
        signum = interrupt.pending() or signal.SIGINT
        interrupt.mute()  # the outcome is reported here: no second line from run()
        _err(f"batch {manifest} interrupted: finished caches are in place, unfinished jobs left "
             "no files" + (" (see the report)" if report or junit else ""))
        return interrupt.exit_code(signum)
    _err(result.summary())
    return result.exit_code



def _add_commands() -> None:
    from burnbake.cli.blender import blender_addon  # each in its own module: main.py holds
    from burnbake.cli.export import export  # the group

    cli.add_command(export)
    cli.add_command(blender_addon)


_add_commands()


def run(invoke) -> int:
    """Call ``invoke()``; one line on stderr for every failure; the exit code 0, 1 or 2.

    A SIGINT or SIGTERM (a farm cancelling the job) unwinds the bake, whose temporary is
    removed, and ends with exit 128 + the signal (130, 143: what shells and Python report) and
    one line saying whether the cache was written.
    """
    restore = interrupt.install()
    try:
        return _exit_code(invoke)
    finally:  # a host process calling main() (or CliRunner) gets its own handlers back
        restore()


def _exit_code(invoke) -> int:
    try:
        result = invoke()
        interrupt.checkpoint()  # a signal whose raise a library swallowed
    except BaseException as e:
        signum = interrupt.pending()
        # whatever a library made of the signal (an IndexError, "cannot be read as a mesh"),
        # the signal is the cause
        if signum is None and not isinstance(e, (KeyboardInterrupt, click.exceptions.Abort)):
            return _failure(e)
        signum = signum if signum is not None else signal.SIGINT
        _err(interrupt.describe(signum))
        return interrupt.exit_code(signum)
    return result if isinstance(result, int) else EXIT_OK


def _failure(error: BaseException) -> int:
    try:
        raise error
    except click.exceptions.Exit as e:
        return e.exit_code
    except click.ClickException as e:  # bad flags or arguments: one line, not click's usage block
        _err(e.format_message().replace("\n", " "))
        return EXIT_BAD_INPUT
    except InputError as e:
        _err(str(e))
        return EXIT_BAD_INPUT
    except TargetBusy as e:  # the bake never started: no "bake failed"
        _err(str(e))
        return EXIT_FAILED
    except BurnbakeError as e:
        _err(f"bake failed: {e}")
        return EXIT_FAILED
    except Exception as e:  # an unexpected failure is still one line; BURNBAKE_DEBUG shows it all
        import os

        if os.environ.get("BURNBAKE_DEBUG"):
            raise
        _err(f"bake failed: {type(e).__name__}: {e}".replace("\n", " "))
        return EXIT_FAILED


def main(argv=None):
    """The console script: ``burnbake …``."""
    cli.main(args=argv, prog_name="burnbake")


if __name__ == "__main__":
    main()
