"""CacheWriter: the stage, its metadata, the periodic saves and the temp-file/rename lifecycle."""

from __future__ import annotations

import os
import pathlib
import re

import numpy as np
from pxr import Kind, Sdf, Tf, Usd, UsdGeom, UsdShade

from burnbake.base import config, interrupt
from burnbake.base.errors import BurnbakeError

from burnbake.outputs.usd.looks import bind_material, define_flame_material, define_looks, define_smoke_material
from burnbake.outputs.usd.names import (BLOCKS_PATH, CHAR_PRIMVAR, EMISSION_PRIMVAR, FIRE_PATH, FIRE_POINTS_PATH, LOOKS_PATH, MESH_PATH,
                    MESH_PRIMVARS, OPACITY_PRIMVAR, PARTICLE_SCHEMAS, ROOT_PATH, SMOKE_PATH,
                    SMOKE_POINTS_PATH, TEMPERATURE_PRIMVAR)
from burnbake.outputs.usd.parts import MeshPart
from burnbake.outputs.usd.points import PointsPart, pair_proxy, pool_points
from burnbake.outputs.usd.scene import (_BLOCK_KEYS, _POOLS, BlocksSpec, ParticleSpec, _blocks_part, _frame_dict,
                    _particle_scales, _particles_part, _pool_count, cache_bytes)
from burnbake.outputs.usd.target import TargetLock, check_target, temp_path  # noqa: F401


# what each array of a frame is called in the cache, for the non-finite guard's message
_ARRAY_NAMES = {"points": "points", "normals": "normals", "colors": "displayColor",
                "emission": EMISSION_PRIMVAR, "temperature": TEMPERATURE_PRIMVAR,
                "char": CHAR_PRIMVAR}


def _refuse_non_finite(frame: int, *, blocks, fire, smoke, **mesh) -> None:
    """The last guard: a frame holding a NaN or an inf is never written. Preset ranges keep the
    kernels finite; should one still overflow, the bake fails naming the array and the frame
    (BurnbakeError, exit 1) rather than claim success for a cache renderers choke on."""
    arrays = [(f"{MESH_PATH}.{_ARRAY_NAMES[k]}", v) for k, v in mesh.items()]
    for prim, pool in ((BLOCKS_PATH, blocks), (FIRE_PATH, fire), (SMOKE_PATH, smoke)):
        if hasattr(pool, "items"):
            arrays += [(f"{prim}.{k}", v) for k, v in pool.items()]
    for name, values in arrays:
        if values is None:
            continue
        a = np.asarray(values)
        # a NaN makes the min NaN, an inf the min or the max: two passes, no (N,) temporary
        if a.dtype.kind == "f" and a.size and np.isfinite(a.min()) and np.isfinite(a.max()):
            continue
        if a.dtype.kind in "fc" and a.size and not np.isfinite(a).all():
            bad = int(a.size - np.count_nonzero(np.isfinite(a)))
            raise BurnbakeError(f"frame {frame}: {name} holds {bad:,} non-finite values (NaN or "
                                f"inf); a cache with them is never written")


def _full_disk(path: pathlib.Path) -> str:
    """': No space left on device (N bytes free)' when the file system of ``path`` is full, as
    USD's failed Export does not say why; else ''."""
    try:
        st = os.statvfs(path.parent)
    except OSError:
        return ""
    free = st.f_bavail * st.f_frsize
    return f": No space left on device ({free:,} bytes free)" if free < (1 << 20) else ""


def _tf_reason(error: Exception) -> str:
    """The first message of a Tf error, without its C++ location ("No space left on device")."""
    messages = re.findall(r" : '(.*)'\s*$", str(error), re.MULTILINE)
    text = messages[0] if messages else " ".join(str(error).split())
    return text.rsplit(": ", 1)[-1] or "USD gave no reason"


def _set_stage_metadata(stage, *, fps, start_frame, end_frame, up_axis, meters_per_unit):
    axis = {"Y": UsdGeom.Tokens.y, "Z": UsdGeom.Tokens.z}.get(str(up_axis).upper())
    if axis is None:
        raise ValueError(f"up_axis: expected 'Y' or 'Z', got {up_axis!r}")
    if not fps > 0:
        raise ValueError(f"fps: expected > 0, got {fps!r}")
    if not meters_per_unit > 0:
        raise ValueError(f"meters_per_unit: expected > 0, got {meters_per_unit!r}")
    if int(end_frame) < int(start_frame):
        raise ValueError(f"end_frame {end_frame} is before start_frame {start_frame}")
    UsdGeom.SetStageUpAxis(stage, axis)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    stage.SetTimeCodesPerSecond(float(fps))
    stage.SetFramesPerSecond(float(fps))
    stage.SetStartTimeCode(int(start_frame))
    stage.SetEndTimeCode(int(end_frame))


def _plain_dict(d: dict, where: str = "metadata") -> dict:
    """A copy of ``d`` that VtDictionary takes: str keys; str/int/float/bool or dict values."""
    out = {}
    for k, v in d.items():
        if not isinstance(k, str):
            raise TypeError(f"{where}: key {k!r} is not a str")
        if isinstance(v, dict):
            out[k] = _plain_dict(v, f"{where}.{k}")
        elif isinstance(v, (bool, int, float, str)):
            out[k] = v
        elif isinstance(v, (np.integer, np.floating, np.bool_)):
            out[k] = v.item()
        else:
            raise TypeError(f"{where}.{k}: {type(v).__name__} is not str/int/float/dict")
    return out


_POINT_DOCS = {  # the Points' float primvars, one value per live particle
    TEMPERATURE_PRIMVAR: "Particle temperature in [0, 1]: 1 at spawn, 0 at death.",
    OPACITY_PRIMVAR: "Particle opacity in [0, 1]; fades as it ages.",
    "displayOpacity": "= burn:opacity, for renderers and materials.",
}
# fire's colour primvars beside displayColor, one value per particle
_COLOR_DOCS = {EMISSION_PRIMVAR: "Flame emission, linear RGB, HDR (displayColor is its hue)."}


class CacheWriter:
    """Streams a bake into a .usdc cache: /Burn (default prim), /Burn/Mesh, /Burn/Looks, and
    /Burn/Blocks, /Burn/Fire, /Burn/Smoke when ``blocks``, ``fire``, ``smoke`` are given (a
    ParticleSpec of count 0 writes no instancer).

    /Burn has kind component. particle_schema: "instancer" (/Burn/Fire, /Burn/Smoke), "points"
    (/Burn/FirePoints, /Burn/SmokePoints, the live particles) or "both" (points.py says how the
    two are paired). primvars: the mesh's per-vertex primvars (MESH_PRIMVARS, default all);
    velocities: the mesh's velocities (MeshPart says how they are computed).

    Written to a temporary ``.<name>.<pid>.tmp.usdc`` beside the target, saved every ``save_every``
    frames (a crate layer appends on save, so memory stays flat), renamed into place by close().
    A ``.usda`` target is streamed the same way and exported to text by close() (a text layer
    is rewritten whole on every save, so it could not stream).
    Frames are time codes; they must increase and lie in [start_frame, end_frame]. Use from one
    thread. As a context manager: close() on success, abort() on an exception.

    The writer holds the target's lock (target.TargetLock) from construction to close() or
    abort(); when another writer holds it, ``wait`` waits for it (calling ``on_wait(holder)``
    first), else TargetBusy is raised. Taking the lock removes the temporaries earlier
    writers left behind (``removed``).
    """

    def __init__(
        self,
        path,
        *,
        faces,
        face_uv=None,
        fps: float,
        start_frame: int,
        end_frame: int,
        up_axis: str = "Y",
        meters_per_unit: float = 1.0,
        metadata: dict | None = None,
        roughness: float = 0.8,
        save_every: int = config.SAVE_EVERY_FRAMES,
        topology: str = "constant",
        blocks: BlocksSpec | None = None,
        fire: ParticleSpec | None = None,
        smoke: ParticleSpec | None = None,
        wait: bool = False,
        on_wait=None,
        particle_schema: str = "both",
        primvars=MESH_PRIMVARS,
        velocities: bool = True,
    ):
        self.target = check_target(path)
        if particle_schema not in PARTICLE_SCHEMAS:
            raise ValueError(f"particle_schema: expected one of {PARTICLE_SCHEMAS}, "
                             f"got {particle_schema!r}")
        if save_every < 1:
            raise ValueError(f"save_every: expected >= 1, got {save_every}")
        self.save_every = int(save_every)  # capped by bytes once the parts exist
        self.start_frame, self.end_frame = int(start_frame), int(end_frame)
        # .usda: frames stream into a crate temp (text layers cannot append on save); close()
        # exports it to the text temp, which is what gets renamed into place
        if self.target.suffix.lower() == ".usda":
            self.text_temp = temp_path(self.target)
            self.temp = self.text_temp.with_suffix(".usdc")
        else:
            self.temp, self.text_temp = temp_path(self.target), None
        custom = _plain_dict(metadata or {})

        self._stage: Usd.Stage | None = None
        self.mesh: MeshPart | None = None
        self.blocks = self.fire = self.smoke = None  # InstancerPart, or None when absent
        self.points: dict[str, PointsPart] = {}  # "fire"/"smoke" → its Points, when written
        # the pools asked for, so a count-0 pool (no part) still takes fire=/smoke= frames
        self._pools = {"fire": fire is not None, "smoke": smoke is not None}
        self._last_frame: int | None = None
        self._unsaved = 0
        self.frames_written = 0
        self._lock = TargetLock(self.target).acquire(wait=wait, on_wait=on_wait)
        self.removed = self._lock.removed
        try:
            self._stage = stage = self._create_stage()
            _set_stage_metadata(
                stage, fps=fps, start_frame=start_frame, end_frame=end_frame,
                up_axis=up_axis, meters_per_unit=meters_per_unit,
            )
            root = UsdGeom.Xform.Define(stage, ROOT_PATH).GetPrim()
            stage.SetDefaultPrim(root)
            Usd.ModelAPI(root).SetKind(Kind.Tokens.component)  # one asset: referenceable whole
            if custom:
                root.SetCustomData(custom)
            material = define_looks(stage, LOOKS_PATH, roughness=roughness)
            self.mesh = MeshPart(stage, MESH_PATH, faces=faces, face_uv=face_uv,
                                 topology=topology, primvars=primvars, velocities=velocities,
                                 fps=fps)
            bind_material(self.mesh.prim, material)
            if blocks is not None:
                self.blocks = _blocks_part(stage, blocks)
            instancers = particle_schema != "points"
            if fire is not None and _pool_count(fire, "fire") and instancers:
                self.fire = _particles_part(
                    stage, FIRE_PATH, fire, proto="Flame",
                    material=define_flame_material(stage, LOOKS_PATH),
                    primvars={
                        TEMPERATURE_PRIMVAR: (
                            Sdf.ValueTypeNames.FloatArray,
                            "Particle temperature in [0, 1]: 1 at spawn, 0 at death."),
                        EMISSION_PRIMVAR: (Sdf.ValueTypeNames.Color3fArray,
                                           _COLOR_DOCS[EMISSION_PRIMVAR]),
                    },
                )
            if smoke is not None and _pool_count(smoke, "smoke") and instancers:
                self.smoke = _particles_part(
                    stage, SMOKE_PATH, smoke, proto="Puff",
                    material=define_smoke_material(stage, LOOKS_PATH),
                    primvars={
                        OPACITY_PRIMVAR: (Sdf.ValueTypeNames.FloatArray,
                                          "Particle opacity in [0, 1]; fades as it ages."),
                        "displayOpacity": (Sdf.ValueTypeNames.FloatArray,
                                           "= burn:opacity, for renderers and materials."),
                    },
                )
            if particle_schema != "instancer":
                self._define_points(stage, fire, smoke)
            # a frame count, capped by bytes so a 1 M-vertex bake does not hold a gigabyte unsaved
            self.frame_bytes = cache_bytes(
                frames=0, vertices=len(np.unique(faces)), faces=self.mesh.n_faces,
                uv=face_uv is not None, topology=topology, blocks=self.blocks.count
                if self.blocks else 0, fire=fire.count if fire else 0,
                smoke=smoke.count if smoke else 0, primvars=self.mesh.primvars,
                velocities=velocities, particle_schema=particle_schema)[0]
            self.save_every = max(1, min(self.save_every,
                                         config.SAVE_EVERY_BYTES // max(1, self.frame_bytes)))
            self._save()  # the static scene reaches disk now; frames append to it
        except BaseException:
            self.abort()
            raise

    def _create_stage(self) -> Usd.Stage:
        # CreateNew refuses a path whose layer is still open: another live writer in this
        # process for the same target. (A leftover temp file on disk is simply overwritten.)
        if Sdf.Layer.Find(str(self.temp)):
            raise RuntimeError(f"{self.temp}: another writer in this process holds this target")
        try:
            return Usd.Stage.CreateNew(str(self.temp))
        except Tf.ErrorException as e:  # a full disk, a quota: the bake fails (exit 1)
            raise BurnbakeError(f"{self.target}: cannot create the temporary {self.temp.name}: "
                                f"{_tf_reason(e)}") from None

    def _define_points(self, stage, fire, smoke) -> None:
        """/Burn/FirePoints and /Burn/SmokePoints for the pools that have slots (points.py)."""
        pools = (("fire", fire, FIRE_POINTS_PATH, "Flame", define_flame_material),
                 ("smoke", smoke, SMOKE_POINTS_PATH, "Smoke", define_smoke_material))
        for name, spec, path, look, define_material in pools:
            if spec is None or not _pool_count(spec, name):
                continue
            primvars = {p: (Sdf.ValueTypeNames.FloatArray, _POINT_DOCS[p]) for p in _POOLS[name][2]}
            primvars.update({p: (Sdf.ValueTypeNames.Color3fArray, _COLOR_DOCS[p])
                             for p in _POOLS[name][3]})
            part = PointsPart(stage, path, primvars={
                "displayColor": (Sdf.ValueTypeNames.Color3fArray, "Linear RGB per particle."),
                **primvars})
            material = stage.GetPrimAtPath(LOOKS_PATH.AppendChild(look))  # the instancer's
            bind_material(part.prim, UsdShade.Material(material) if material
                          else define_material(stage, LOOKS_PATH))
            instancer = getattr(self, name)
            if instancer is not None:
                pair_proxy(instancer.prim, part.prim)
            self.points[name] = part

    def _parts(self) -> list:
        return [p for p in (self.mesh, self.blocks, self.fire, self.smoke, *self.points.values())
                if p is not None]

    # -- frames -----------------------------------------------------------------------------

    def write_frame(self, frame: int, *, points, normals, colors, temperature, char, state,
                    faces=None, face_ids=None, blocks=None, fire=None, smoke=None,
                    emission=None) -> None:
        """Sample every part at time code ``frame``. All arrays are checked before any is
        written: a bad frame raises ValueError and writes nothing.

        Mesh: as in MeshPart.write (faces, face_ids only for varying topology).
        blocks (when the cache has blocks, else None): dict(positions (B, 3) float32,
            orientations (B, 4) float32 unit quaternions (i, j, k, real), invisible_ids (K,)
            int64 the removed blocks' ids; K may be 0).
        fire (when the cache has a fire pool, else None): dict(positions (N, 3) float32,
            velocities (N, 3) float32 units per second, scales (N, 3) float32 (width, height,
            width of the flame prototype) or (N,) uniform ones, orientations (N, 4) float32 unit
            quaternions (i, j, k, real), ids (N,) int64 unique (a new id per spawn),
            invisible_ids (K,) int64 the dead slots' ids, temperature (N,) float32 in [0, 1],
            colors (N, 3) float32 hue, emission (N, 3) float32 linear HDR).
        smoke: positions, velocities, scales, ids, invisible_ids, colors and opacity (N,)
            float32 in [0, 1].
        N is the pool's count, every frame.
        """
        if self._stage is None:
            raise RuntimeError("write_frame on a closed CacheWriter")
        frame = int(frame)
        if not self.start_frame <= frame <= self.end_frame:
            raise ValueError(f"frame {frame} is outside [{self.start_frame}, {self.end_frame}]")
        if self._last_frame is not None and frame <= self._last_frame:
            raise ValueError(f"frame {frame} does not follow frame {self._last_frame}")
        _refuse_non_finite(frame, points=points, normals=normals, colors=colors,
                           emission=emission, temperature=temperature, char=char, blocks=blocks,
                           fire=fire, smoke=smoke)
        commits = [self.mesh.prepare(
            points=points, normals=normals, colors=colors, temperature=temperature, char=char,
            state=state, faces=faces, face_ids=face_ids, emission=emission,
        )]
        if self.blocks is None:
            if blocks is not None:
                raise ValueError("blocks: this cache has no blocks (CacheWriter blocks=None)")
        else:
            if blocks is None:
                raise ValueError("blocks: this cache has blocks; every frame needs their arrays")
            d = _frame_dict(blocks, _BLOCK_KEYS, "blocks")
            commits.append(self.blocks.prepare(
                positions=d["positions"], orientations=d["orientations"],
                invisible_ids=d["invisible_ids"],
            ))
        for name, d in (("fire", fire), ("smoke", smoke)):
            commit = self._prepare_pool(name, d)
            if commit is not None:
                commits.append(commit)
        time = Usd.TimeCode(frame)
        with Sdf.ChangeBlock():  # one change notification per frame, not one per attribute
            for commit in commits:
                commit(time)
        self._last_frame = frame
        self.frames_written += 1
        self._unsaved += 1
        if self._unsaved >= self.save_every:
            self._save()

    def _prepare_pool(self, name: str, d):
        """The commit for one particle pool's frame, or None where the pool writes nothing."""
        part = getattr(self, name)
        points = self.points.get(name)
        keys, value_key, value_primvars, colors = _POOLS[name]
        if d is None:
            if part is not None or points is not None:
                raise ValueError(f"{name}: this cache has a {name} pool; every frame needs it")
            return None
        d = _frame_dict(d, keys, name)
        if points is not None:  # the live particles as Points, checked before anything is written
            instanced = None if part is None else self._prepare_instancer(name, part, d)
            shown = getattr(instanced, "visible", None)  # the instancer's check found them
            live = points.prepare(**pool_points(d, {"displayColor": d["colors"], **{
                p: d[value_key] for p in value_primvars}, **{p: d[k] for p, k in colors.items()}},
                live=shown))
            return live if instanced is None else lambda time: (instanced(time), live(time))
        if part is None:
            if not self._pools[name]:
                raise ValueError(f"{name}: this cache has no {name} pool (CacheWriter {name}=None)")
            # a count-0 pool writes nothing, but non-empty arrays for it are a caller's bug
            if any(np.asarray(v).size for v in d.values()):
                raise ValueError(f"{name}: the pool's count is 0, its arrays must be empty")
            return None
        return self._prepare_instancer(name, part, d)

    def _prepare_instancer(self, name: str, part, d):
        """The commit for one pool's PointInstancer frame (``d`` checked by _frame_dict)."""
        _, value_key, value_primvars, colors = _POOLS[name]
        n = part.count
        primvars = {"displayColor": d["colors"], **{p: d[value_key] for p in value_primvars},
                    **{p: d[k] for p, k in colors.items()}}
        return part.prepare(
            positions=d["positions"], velocities=d["velocities"],
            orientations=d.get("orientations"),
            scales=_particle_scales(d["scales"], n, f"{name}.scales"), ids=d["ids"],
            # protoIndices every frame alongside ids: some importers read them as a pair
            proto_indices=np.zeros(n, np.int32), invisible_ids=d["invisible_ids"],
            primvars=primvars,
        )

    def _save(self) -> None:
        reason = "USD gave no reason"
        try:
            saved = self._stage.GetRootLayer().Save()
        except Tf.ErrorException as e:
            saved, reason = False, _tf_reason(e)
        if not saved:  # disk full, folder gone: the bake fails (exit 1), the caller aborts
            raise BurnbakeError(f"{self.temp}: saving the cache failed: {reason}")
        self._unsaved = 0

    # -- lifecycle --------------------------------------------------------------------------

    def close(self) -> pathlib.Path:
        """Final save, then rename the temp onto the target; returns the target.

        On failure the temp is removed and the error re-raised: the target is never half-written.
        """
        if self._stage is None:
            raise RuntimeError("close on a closed or aborted CacheWriter")
        try:
            self.mesh.finish()  # the last frame's velocities
            self._save()
            done = self.temp
            if self.text_temp is not None:
                try:
                    exported = self._stage.GetRootLayer().Export(str(self.text_temp))
                except Tf.ErrorException:
                    exported = False
                if not exported:
                    raise BurnbakeError(f"{self.text_temp}: writing the text cache failed"
                                        + _full_disk(self.text_temp))
                done = self.text_temp
            self._release()
            interrupt.checkpoint()  # a signal already received: no commit
            with interrupt.deferred():  # renamed and recorded as one step, whatever signal comes
                os.replace(done, self.target)
                interrupt.note_written(self.target)
            if done != self.temp:
                self.temp.unlink()
        except BaseException:
            self.abort()
            raise
        self._lock.release()  # after the rename: see target.py
        return self.target

    def abort(self) -> None:
        """Drop the stage and remove the temp file; the target is untouched. Safe to repeat."""
        self._release()
        for temp in (self.temp, self.text_temp):
            try:
                if temp is not None:
                    temp.unlink()
            except FileNotFoundError:
                pass
        self._lock.release()  # after the temp is gone: see target.py

    def _release(self) -> None:
        # Dropping the last reference closes the layer (and its mapping of the temp file).
        self._stage = None
        self.mesh = self.blocks = self.fire = self.smoke = None
        self.points = {}

    def __enter__(self) -> CacheWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

