"""burnbake: bake a burning mesh into a time-sampled USD cache.

The method is Amarasinghe & Parberry, "Towards Fast, Believable Real-time Rendering of Burning
Objects in Video Games" (FDG 2011), as made precise in docs/model.md.

    import burnbake
    report = burnbake.bake("crate.obj", output="crate.usdc", preset="wood")

The public names import lazily: `import burnbake` and `burnbake --help` stay cheap.
"""

from .version import __version__

_PUBLIC = {
    "bake": ("baking", "bake"),
    "BakeReport": ("baking", "BakeReport"),
    "load_mesh": ("mesh", "load_mesh"),
    "load_preset": ("preset", "load_preset"),
    "Preset": ("preset", "Preset"),
    "read_cache_info": ("io.usd", "read_cache_info"),
    "CacheInfo": ("io.usd", "CacheInfo"),
    "preview": ("preview", "preview"),
    "PreviewReport": ("preview", "PreviewReport"),
    "InputError": ("errors", "InputError"),
    "BurnbakeError": ("errors", "BurnbakeError"),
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
