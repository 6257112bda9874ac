"""``burnbake blender-addon``: write out the Blender add-on shipped in the package."""

from __future__ import annotations

import click

from burnbake.base.errors import InputError

ADDON = ("burnbake.outputs", "blender_addon.py")


def addon_source() -> str:
    """The add-on's text (burnbake/outputs/blender_addon.py, as installed)."""
    from importlib.resources import files

    return files(ADDON[0]).joinpath(ADDON[1]).read_text(encoding="utf-8")


def write_addon(path) -> "pathlib.Path":
    """Write the add-on to ``path`` (a .py file), whole or not at all."""
    import os
    import pathlib
    import tempfile

    path = pathlib.Path(path)
    if path.suffix != ".py":
        raise InputError("--output", f"expected a .py file name (Blender installs a .py add-on), "
                                     f"got {str(path)!r}")
    if path.is_dir():
        raise InputError("--output", f"expected a file name, got the folder {str(path)!r}")
    if not path.parent.is_dir():
        raise InputError("--output", f"expected an existing folder, got {str(path.parent)!r}")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(addon_source())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    return path


@click.command("blender-addon")
@click.option("--output", "-o", required=True, type=click.Path(),
              help="Where to write the add-on, e.g. burnbake_cache.py; install it in Blender "
                   "from Edit > Preferences > Add-ons > Install from Disk.")
def blender_addon(output):
    """Write the Blender add-on (File > Import > burnbake cache: the USD import with fire,
    smoke and burnt materials)."""
    path = write_addon(output)
    click.echo(f"burnbake: wrote the Blender add-on {path} (module {path.stem})", err=True)
