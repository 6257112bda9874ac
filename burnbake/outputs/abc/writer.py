"""write_alembic: a cache's frames into one Alembic (.abc, Ogawa) archive, whole or not at all."""

from __future__ import annotations

import gc
import os
import pathlib
import time
import types
from dataclasses import asdict, dataclass, field

from burnbake.base.errors import BurnbakeError, InputError
from burnbake.base.framespec import parse_frame_spec, parse_layers
from burnbake.base.version import __version__
from burnbake.outputs.abc.objects import MeshObject, PointsObject, root_xform
from burnbake.outputs.abc.source import POOL_OBJECTS, MeshSource, pool_sample
from burnbake.outputs.usd.reader import CacheReader

_MISSING_EXTRA = 'needs the alembic extra (pip install "burnbake[alembic]")'


@dataclass
class AlembicReport:
    """What an Alembic export wrote."""

    output: str  # the .abc file
    files: list[str]  # every file written (the one archive)
    bytes: int  # their size on disk
    frames: int  # samples per object
    seconds: float  # wall time of the export
    frame_list: list[int] = field(default_factory=list)  # the cache frames written, in order
    objects: list[str] = field(default_factory=list)  # the shapes (/Burn/Mesh/MeshShape, ...)
    fps: float = 24.0

    def to_json(self) -> dict:
        return asdict(self)


def bindings() -> types.SimpleNamespace:
    """The alembic3d modules (Abc, AbcGeom, AbcCoreAbstract) and its imath; InputError naming
    --to abc when the optional extra is not installed."""
    try:
        import imath
        from alembic3d import Abc, AbcCoreAbstract, AbcGeom
    except ImportError:
        raise InputError("--to abc", _MISSING_EXTRA) from None
    return types.SimpleNamespace(Abc=Abc, AbcGeom=AbcGeom, AbcCoreAbstract=AbcCoreAbstract,
                                 imath=imath)


def temp_path(output: pathlib.Path) -> pathlib.Path:
    """The temporary an export writes beside ``output`` and renames onto it when complete."""
    return output.with_name(f".{output.name}.{os.getpid()}.tmp.abc")


def _check_output(output) -> pathlib.Path:
    output = pathlib.Path(output)
    if output.suffix.lower() != ".abc" or output.is_dir():
        raise InputError("--output", f"expected an .abc file name, got {str(output)!r}")
    if not output.parent.is_dir():
        raise InputError("--output", f"expected a path in an existing folder, got {str(output)!r}")
    return output


def time_sampling(abc, frames: list[int], fps: float):
    """Frame f at time f / fps: uniform (one frame, or evenly spaced frames: 1:240x2 steps 2/fps)
    where it can be, else acyclic with each frame's time."""
    c = abc.AbcCoreAbstract
    steps = {b - a for a, b in zip(frames, frames[1:])}
    if len(steps) <= 1:
        step = steps.pop() if steps else 1
        return c.TimeSampling(step / fps, frames[0] / fps)
    times = c.TimeVector()
    times.extend([f / fps for f in frames])
    return c.TimeSampling(c.TimeSamplingType(c.AcyclicFlag()), times)


def write_alembic(cache_path, output_path, frames=None, layers=("mesh", "fire", "smoke"),
                  progress=None) -> AlembicReport:
    """Write ``cache_path``'s frames (a FrameSpec such as "1:240x2", None: all) and ``layers``
    (of mesh, fire, smoke; a pool the cache lacks is skipped, layers it has none of are
    refused) to ``output_path`` (.abc).

    progress: called as progress(done_frames, total_frames, seconds) after each frame.
    InputError (exit 2) for a missing extra, bad frames or layers, a missing or non-burnbake
    cache or an unusable output name; BurnbakeError (exit 1) when writing fails. The output
    appears whole or not at all: an earlier file there stays until the new one is complete.
    """
    t0 = time.perf_counter()
    abc = bindings()
    output = _check_output(output_path)
    layers = parse_layers(layers)
    reader = CacheReader(cache_path)
    frame_list = parse_frame_spec(frames, reader.frames)
    pools = [layer for layer in layers if layer in POOL_OBJECTS
             and POOL_OBJECTS[layer] in reader.pools]
    if "mesh" not in layers and not pools:
        have = ",".join(["mesh"] + [p.lower() for p in reader.pools])
        raise InputError("--layers", f"the cache has none of {','.join(layers)} (it has {have})")
    temp = temp_path(output)
    try:
        objects = _write_archive(abc, reader, temp, frame_list, "mesh" in layers, pools,
                                 progress, t0)
        os.replace(temp, output)
    except BaseException as e:
        temp.unlink(missing_ok=True)
        if isinstance(e, (BurnbakeError, KeyboardInterrupt, SystemExit)):
            raise
        raise BurnbakeError(f"{output}: writing the Alembic archive failed: "
                            f"{type(e).__name__}: {e}") from e
    size = output.stat().st_size
    return AlembicReport(output=str(output), files=[str(output)], bytes=size,
                         frames=len(frame_list), seconds=time.perf_counter() - t0,
                         frame_list=frame_list, objects=objects, fps=reader.fps)


def _write_archive(abc, reader, path, frame_list, with_mesh, pools, progress, t0) -> list[str]:
    """Write the archive to ``path``; it is closed (its last reference dropped) on return."""
    archive = abc.Abc.CreateArchiveWithInfo(
        str(path), reader.fps, f"burnbake {__version__}",
        f"burnbake export of {pathlib.Path(reader.path).name}: frames {frame_list[0]}:"
        f"{frame_list[-1]} at {reader.fps:g} fps, up axis {reader.up_axis} (stood Y-up in /Burn)")
    ts = archive.addTimeSampling(time_sampling(abc, frame_list, reader.fps))
    root = root_xform(abc, archive.getTop(), ts, reader.up_axis)
    mesh = MeshObject(abc, root, ts) if with_mesh else None
    source = MeshSource(reader)
    clouds = {layer: PointsObject(abc, root, POOL_OBJECTS[layer], ts) for layer in pools}
    try:
        for i, frame in enumerate(frame_list):
            try:
                if mesh is not None:
                    mesh.write(source.sample(frame))
                for layer, cloud in clouds.items():
                    cloud.write(pool_sample(reader, layer, frame))
            except ValueError as e:  # arrays the cache holds that Alembic cannot
                raise InputError(reader.path, f"frame {frame}: {e}") from None
            if progress is not None:
                progress(i + 1, len(frame_list), time.perf_counter() - t0)
    finally:
        # Alembic writes its index and closes the file when the archive's last reference goes
        del mesh, clouds, root, archive
        gc.collect()
    names = (["Mesh"] if with_mesh else []) + [POOL_OBJECTS[p] for p in pools]
    return [f"/Burn/{name}/{name}Shape" for name in names]
