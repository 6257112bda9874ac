"""burnbake: bake a burning mesh into a time-sampled USD cache.

The method is Amarasinghe & Parberry, "Towards Fast, Believable Real-time Rendering of Burning
Objects in Video Games" (FDG 2011), as made precise in MODEL.md.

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
        return getattr(importlib.import_module(f"{__name__}.{module}"), attr)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
