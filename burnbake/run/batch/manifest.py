"""The batch manifest: defaults and jobs in YAML, validated like presets, planned into Jobs.

```yaml
defaults: {preset: wood, frames: "1:48", fps: 24, overrides: {heat.spread_speed: 0.2}}
jobs:
  - {name: crate, mesh: crate.obj, output: out/crate.usdc, exports: [vat, abc]}
  - {mesh: logpile.obj, preset: paper, output: out/logpile.usdc, seed: 3}
```

Paths are relative to the manifest's folder. Every failure is one line naming the manifest,
the job (index and name) and the key, raised before anything is baked: an InputError (exit 2).
Outputs must lie inside the output root (default: the manifest's folder), symlinks resolved.
No numba here: planning a batch, keys included, imports none.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, StrictStr, ValidationError
from pydantic_core import PydanticCustomError

from burnbake.base import config
from burnbake.base.errors import InputError
from burnbake.run.frames import parse_frames
from burnbake.inputs.preset.loading import builtin_presets
from burnbake.inputs.preset.messages import _dotted, _error_message, _first_error
from burnbake.inputs.preset.yaml_reader import _parse_yaml
from burnbake.inputs.preset.schema import Positive, Vec3, _Base, _bounded, _fmt, _kind

_USD_SUFFIXES = (".usdc", ".usd")


def _frames(value):
    if isinstance(value, bool) or not isinstance(value, (str, int, list, tuple)):
        raise PydanticCustomError("frames", "expected START:END (e.g. 1:240), got {got}",
                                  {"got": _fmt(value)})
    if isinstance(value, (list, tuple)) and (
            len(value) != 2 or not all(isinstance(v, int) and not isinstance(v, bool)
                                       for v in value)):
        raise PydanticCustomError("frames", "expected [START, END] (two integers), got {got}",
                                  {"got": _fmt(value)})
    try:
        return parse_frames(value)
    except InputError as e:
        raise PydanticCustomError("frames", "{msg}", {"msg": e.message}) from None


def _overrides(value):
    """A list of 'key.path=value' strings, or a mapping key.path: value (YAML values)."""
    if isinstance(value, dict):
        return tuple(f"{k}={json.dumps(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) and "=" in v for v in value):
        return tuple(value)
    raise PydanticCustomError(
        "overrides", "expected a mapping of key.path: value or a list of 'key.path=value', got "
        "{got}", {"got": _fmt(value)})


def _exports(value):
    """A list of export targets (vat, abc), each once; a single name is a list of one."""
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, (list, tuple)) or not all(v in EXPORTS for v in items):
        raise PydanticCustomError("exports", "expected a list of {names}, got {got}",
                                  {"names": " and ".join(EXPORTS), "got": _fmt(value)})
    return tuple(dict.fromkeys(items))


EXPORTS = ("vat", "abc")  # burnbake export --to, run after the bake into OUTPUT_STEM.vat/.abc
Exports = Annotated[tuple[str, ...], BeforeValidator(_exports)]
Frames = Annotated[tuple[int, int], BeforeValidator(_frames)]
Overrides = Annotated[tuple[str, ...], BeforeValidator(_overrides)]


class Settings(_Base):
    """What a job and the defaults share; unset (None) falls back to the defaults, then to
    burnbake bake's own defaults."""

    preset: StrictStr | None = None  # a built-in name or a .yaml path
    frames: Frames | None = None
    # the ranges `burnbake bake` holds its flags to, so a plan (and --dry-run) refuses what a
    # bake would, before anything is baked
    fps: _bounded(float, config.MIN_FPS, config.MAX_FPS) | None = None
    substeps: _bounded(int, 1, 64) | None = None
    seed: _bounded(int, 0) | None = None
    device: Literal["auto", "cpu", "cuda"] | None = None
    overrides: Overrides | None = None
    ignite: tuple[Vec3, ...] | None = None
    up_axis: Literal["Y", "Z"] | None = None
    meters_per_unit: Positive | None = None
    exports: Exports | None = None


class JobSpec(Settings):
    name: StrictStr | None = None
    mesh: StrictStr
    output: StrictStr


class Manifest(_Base):
    defaults: Settings = Settings()
    jobs: tuple[JobSpec, ...]


# what `burnbake bake` does when neither the job nor the defaults say
BAKE_DEFAULTS = dict(preset="wood", frames=(1, 240), fps=24.0, substeps=None, seed=0,
                     device="auto", overrides=(), ignite=(), up_axis="Y", meters_per_unit=1.0,
                     exports=())


@dataclass
class Job:
    """One planned bake: absolute paths, every setting resolved, the inputs key.

    key: burnbake.run.cachekey's key of these inputs; None when it could not be computed (the
    mesh is missing or unreadable: ``error`` says so and the job fails without a worker).
    """

    index: int
    name: str
    mesh: str
    output: str
    preset: str
    frames: tuple[int, int]
    fps: float
    substeps: int | None
    seed: int
    device: str
    overrides: tuple[str, ...]
    ignite: tuple
    up_axis: str
    meters_per_unit: float
    exports: tuple[str, ...] = ()
    key: str | None = None
    error: str | None = None

    def export_path(self, to: str) -> str:
        """Where export ``to`` goes: beside the cache, OUTPUT_STEM.vat (a folder) or .abc."""
        return str(Path(self.output).with_suffix(f".{to}"))

    @property
    def frame_count(self) -> int:
        return self.frames[1] - self.frames[0] + 1

    def to_dict(self) -> dict:
        """Plain data for a worker process or a Dask task."""
        return asdict(self)


def _read(path: Path) -> str:
    label = str(path)
    limit = config.MAX_MANIFEST_BYTES
    try:
        if path.is_dir():
            raise InputError(label, "expected a manifest .yaml file, got a folder")
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise InputError(label, "expected an existing manifest file, got no such file") from None
    except OSError as e:
        raise InputError(label, f"expected a readable file, got {e.strerror or e}") from None
    if len(data) > limit:
        raise InputError(label, f"expected a manifest of at most {limit >> 20} MiB, got more")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(label, f"expected UTF-8 text, got an undecodable byte at offset {e.start}") from None


def _job_label(label: str, raw: Any, index: int) -> str:
    name = None
    jobs = raw.get("jobs") if isinstance(raw, dict) else None
    if isinstance(jobs, list) and index < len(jobs) and isinstance(jobs[index], dict):
        name = jobs[index].get("name")
    return f"{label}: jobs[{index}]" + (f" ({name})" if isinstance(name, str) else "")


def _to_input_error(exc: ValidationError, label: str, raw: Any) -> InputError:
    loc, message = _error_message(_first_error(exc), Manifest)
    if len(loc) >= 2 and loc[0] == "jobs" and isinstance(loc[1], int):
        where = _job_label(label, raw, loc[1])
        rest = _dotted(loc[2:])
        return InputError(f"{where}: {rest}" if rest else where, message)
    return InputError(f"{label}: {_dotted(loc)}" if loc else label, message)


def load_manifest(path) -> Manifest:
    """Read and validate a manifest (InputError: one line naming the file, job and key)."""
    path = Path(path)
    label = str(path)
    raw = _parse_yaml(_read(path), label)
    if not isinstance(raw, dict):
        raise InputError(label, f"expected a mapping with defaults and jobs, got {_kind(raw)}")
    if isinstance(raw.get("jobs"), list) and not raw["jobs"]:
        raise InputError(f"{label}: jobs", "expected at least one job, got an empty list")
    try:
        return Manifest.model_validate(raw)
    except ValidationError as e:
        raise _to_input_error(e, label, raw) from None
    except RecursionError:
        raise InputError(label, "expected a manifest nested at most a few levels deep") from None


def inside(path: Path, root: Path) -> bool:
    """Whether ``path`` lies in ``root`` once every symlink on the way is resolved."""
    real, top = path.resolve(), root.resolve()
    return real == top or top in real.parents


def _preset_spec(value: str, folder: Path) -> str:
    if value in builtin_presets():
        return value
    p = Path(value)
    return str(p if p.is_absolute() else folder / p)


def plan(manifest: Manifest, manifest_path, output_root=None) -> list[Job]:
    """The manifest's jobs with paths resolved (relative to the manifest's folder) and outputs
    checked against ``output_root`` (default: that folder), each with its inputs key. Raises
    InputError for an output outside the root, not .usdc/.usd, or shared by two jobs, for
    duplicate names, and for a preset or override that does not load. A missing mesh is the
    job's failure (``Job.error``), not the manifest's."""
    manifest_path = Path(manifest_path)
    folder = manifest_path.resolve().parent
    root = Path(output_root).resolve() if output_root is not None else folder
    label = str(manifest_path)
    d = manifest.defaults
    jobs: list[Job] = []
    names: dict[str, int] = {}
    outputs: dict[Path, int] = {}
    presets: dict = {}  # (preset, overrides) -> Preset: each loaded once
    for i, spec in enumerate(manifest.jobs):
        def setting(key):
            for source in (spec, d):
                value = getattr(source, key)
                if value is not None:
                    return value
            return BAKE_DEFAULTS[key]

        where = f"{label}: jobs[{i}]" + (f" ({spec.name})" if spec.name else "")
        out = Path(spec.output)
        out = out if out.is_absolute() else folder / out
        if out.suffix.lower() not in _USD_SUFFIXES:
            raise InputError(f"{where}: output", f"expected a .usdc or .usd path, got {spec.output!r}")
        if not inside(out, root):
            raise InputError(f"{where}: output", f"expected a path inside the output root {root} "
                             f"(--output-root), got {spec.output!r} ({out.resolve()})")
        real = out.resolve()
        if real in outputs:
            raise InputError(f"{where}: output", f"expected a path no other job writes, got "
                             f"{spec.output!r}, also the output of jobs[{outputs[real]}]")
        outputs[real] = i
        name = spec.name or spec.output  # as README says: the output path
        if name in names:
            raise InputError(f"{where}: name", f"expected a name no other job has, got {name!r}, "
                             f"also the name of jobs[{names[name]}]")
        names[name] = i
        mesh = Path(spec.mesh)
        overrides = tuple(d.overrides or ()) + tuple(spec.overrides or ())
        jobs.append(Job(
            index=i, name=name, mesh=str(mesh if mesh.is_absolute() else folder / mesh),
            output=str(out), preset=_preset_spec(setting("preset"), folder),
            frames=tuple(setting("frames")), fps=float(setting("fps")),
            substeps=setting("substeps"), seed=int(setting("seed")), device=setting("device"),
            overrides=overrides, ignite=tuple(tuple(p) for p in setting("ignite")),
            up_axis=setting("up_axis"), meters_per_unit=float(setting("meters_per_unit")),
            exports=tuple(setting("exports")),
        ))
        for to in jobs[-1].exports:  # x.usdc and x.usd of two jobs would share x.vat
            target = Path(jobs[-1].export_path(to)).resolve()
            if target in outputs:
                raise InputError(f"{where}: exports", f"expected an export path no other job "
                                 f"writes, got {jobs[-1].export_path(to)!r}, also written by "
                                 f"jobs[{outputs[target]}]")
            outputs[target] = i
        _add_key(jobs[-1], where, presets)
    return jobs


def _add_key(job: Job, where: str, presets: dict) -> None:
    """job.key from the mesh's bytes and the resolved preset (cheap: no model, no numba)."""
    from burnbake.run.cachekey import inputs_key
    from burnbake.inputs.preset import load_preset

    spec = (job.preset, job.overrides)
    if spec not in presets:
        try:
            presets[spec] = load_preset(*spec)
        except InputError as e:
            if e.where.startswith("--set "):
                raise InputError(f"{where}: overrides: {e.where[6:]}", e.message) from None
            raise InputError(f"{where}: preset: {e.where}", e.message) from None
    preset = presets[spec]
    job.substeps = job.substeps or preset.substeps
    if not Path(job.mesh).is_file():
        job.error = f"{job.mesh}: expected an existing mesh file, got no such file"
        return
    try:
        job.key = inputs_key(job.mesh, preset.hash(), frames=job.frames, fps=job.fps,
                             substeps=job.substeps, seed=job.seed, ignite=job.ignite,
                             up_axis=job.up_axis, meters_per_unit=job.meters_per_unit)
    except OSError as e:
        job.error = f"{job.mesh}: expected a readable mesh file, got {e.strerror or e}"
