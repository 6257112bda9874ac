"""``burnbake export``: a cache into a VAT folder or an Alembic file (burnbake.outputs.export).

Exit codes as for bake: 0 written, 1 the export failed, 2 bad input (nothing written).
"""

from __future__ import annotations

import json

import click

from burnbake.base.errors import EXIT_FAILED, BurnbakeError, InputError


def _err(message: str) -> None:
    click.echo(f"burnbake: {message}", err=True)


@click.command("export")
@click.argument("cache", type=click.Path(dir_okay=False))
@click.option("--to", "to", required=True, type=click.Choice(["vat", "abc"]),
              help="vat: a folder of vertex-animation textures, glTF carriers and metadata "
                   "(docs/vat.md); abc: an Alembic cache (needs the alembic extra).")
@click.option("--output", "-o", required=True, type=click.Path(),
              help="The VAT folder, or the .abc file; written whole or not at all.")
@click.option("--frames", default=None, metavar="FRAMESPEC",
              help="START:END[xSTRIDE] (inclusive), or a comma-separated list of them; "
                   "1:240x2 halves the frames [default: every frame of the cache].")
@click.option("--max-width", default=4096, show_default=True, type=int, metavar="TEXELS",
              help="VAT: the textures' widest row; vertices wrap onto more rows a frame.")
@click.option("--precision", default="half", show_default=True,
              type=click.Choice(["half", "float", "png16"]),
              help="VAT: half or float EXR, or 16-bit PNG quantised within the bounds "
                   "(engines without float textures).")
@click.option("--layers", default="mesh,fire,smoke", show_default=True,
              help="What to export: any of mesh, fire, smoke, comma-separated.")
@click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")
@click.option("--json", "as_json", is_flag=True, help="Print the export report as JSON on stdout.")
def export(cache, to, output, frames, max_width, precision, layers, quiet, as_json):
    """Export CACHE (a burnbake .usdc) to what game engines import: VAT or Alembic."""
    from burnbake.outputs.export import export as run_export

    try:
        report = run_export(cache, to=to, output=output, frames=frames, max_width=max_width,
                            precision=precision, layers=layers,
                            progress=None if quiet else lambda line: _err(line))
    except InputError:
        raise
    except BurnbakeError as e:
        _err(f"export failed: {e}")
        return EXIT_FAILED
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    elif not quiet:
        _err(f"wrote {report.output}: {len(report.files)} file{'s' * (len(report.files) != 1)}, "
             f"{report.bytes / 1e6:.2f} MB ({report.ratio:.1%} of the cache's "
             f"{report.cache_bytes / 1e6:.2f} MB), {len(report.frames)} frames, "
             f"{report.seconds:.1f}s")
