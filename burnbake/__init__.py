"""burnbake: bake a burning mesh into a time-sampled USD cache.

The method is Amarasinghe & Parberry, "Towards Fast, Believable Real-time Rendering of Burning
Objects in Video Games" (FDG 2011), as made precise in MODEL.md.

    import burnbake
    report = burnbake.bake("crate.obj", output="crate.usdc", preset="wood")
"""

from .version import __version__

from .bake import BakeReport, bake  # noqa: E402  (the function shadows its module on purpose)
from .errors import BurnbakeError, InputError  # noqa: E402
from .mesh import load_mesh  # noqa: E402
from .preset import load_preset  # noqa: E402

__all__ = ["bake", "BakeReport", "load_mesh", "load_preset", "InputError", "BurnbakeError",
           "__version__"]
