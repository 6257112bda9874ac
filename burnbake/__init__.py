"""burnbake: bake a burning mesh into a time-sampled USD cache.

The method is Amarasinghe & Parberry, "Towards Fast, Believable Real-time Rendering of Burning
Objects in Video Games" (FDG 2011), as made precise in docs/model.md.

    import burnbake
    report = burnbake.bake("crate.obj", output="crate.usdc", preset="wood")
    burnbake.export("crate.usdc", to="vat", output="crate.vat")       # ExportReport

The public names import lazily: `import burnbake` and `burnbake --help` stay cheap.
"""

import os as _os

from burnbake.base.version import __version__

# cli/ and presets/ sit at the repository's top (the design card's layout) and the wheel
# installs them inside the package (pyproject's package-dir). Run from a checkout that was not
# installed, the package finds them beside itself, so `python -m burnbake` and `pytest` work
# there as they are.
_CHECKOUT = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if (not _os.path.isdir(_os.path.join(__path__[0], "cli"))
        and _os.path.isfile(_os.path.join(_CHECKOUT, "cli", "__init__.py"))):
    __path__.append(_CHECKOUT)

_PUBLIC = {
    "bake": ("run.bake", "bake"),
    "BakeReport": ("run.bake", "BakeReport"),
    "export": ("outputs.export", "export"),
    "ExportReport": ("outputs.export", "ExportReport"),
    "load_mesh": ("inputs.mesh", "load_mesh"),
    "load_preset": ("inputs.preset", "load_preset"),
    "Preset": ("inputs.preset", "Preset"),
    "read_cache_info": ("outputs.usd", "read_cache_info"),
    "CacheInfo": ("outputs.usd", "CacheInfo"),
    "preview": ("preview", "preview"),
    "PreviewReport": ("preview", "PreviewReport"),
    "InputError": ("base.errors", "InputError"),
    "BurnbakeError": ("base.errors", "BurnbakeError"),
}

__all__ = [*_PUBLIC, "__version__"]


def __getattr__(name):
    if name in _PUBLIC:
        import importlib

        module, attr = _PUBLIC[name]
        value = getattr(importlib.import_module(f"{__name__}.{module}"), attr)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    # the lazy names too: dir(burnbake) and tab completion show the public API
    return sorted(set(globals()) | set(__all__))
