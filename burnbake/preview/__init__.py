"""Preview turntables: render a baked cache to EXR (or PNG) frames and a contact sheet.

A software renderer in the project's one-formula-two-targets style: per-element functions
(decorated with burnbake.physics.jit.device, so each compiles for the CPU and to PTX) and CPU prange
launchers in burnbake/preview/kernels.py. By what the modules hold:

    spec      frames (usdrecord FrameSpecs), output names with '#' placeholders, size, layers
    frames    one frame of the cache (read through pxr) as plain arrays: mesh, sprites
    camera    the auto turntable, a camera prim, the key light and its shadow view
    raster    projection and z-buffered, perspective-correct triangle coverage of a tile
    shade     per-pixel shading: key light with a shadow map, sky fill, emission, the ground
    sprites   fire and smoke as soft camera-facing sprites (shape, projection, look, splat)
    color     blackbody ramp, luminance;  tonemap  HDR → sRGB 8 bits
    render    the host driver (buffers, binning, the back-to-front sort)
    exr       EXR and PNG files through OpenImageIO;  sheet  the contact sheet (Pillow)
    api       preview(), the validated public function the CLI calls

Readers and writers (frames, exr, sheet) know nothing of numba; the kernels take arrays and
scalars.
"""

import sys

from burnbake.preview.api import PreviewReport, preview

__all__ = ["PreviewReport", "preview"]


class _CallablePackage(type(sys)):
    """``burnbake.preview`` is both this package and the API function: once the package is
    imported, Python binds the name to the package, so calling it calls preview()."""

    def __call__(self, *args, **kwargs):
        return preview(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
