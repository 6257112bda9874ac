"""Presets: the schema, loading and validation, and regions resolved to per-vertex constants.

A preset is a YAML file (built-in ones live in ``presets/``, installed as ``burnbake.presets``).
Every value has a default, so an empty file is a valid preset. Lengths and speeds are relative to
D, the rest mesh's bounding-box diagonal, unless ``units: absolute`` (MODEL §0); the symbols follow
the paper's Table 1 (MODEL §7).

Public API::

    load_preset(spec, overrides=()) -> Preset        # built-in name or .yaml path, plus --set items
    preset_yaml(preset) -> str                       # full resolved YAML (loads back equal)
    preset_warnings(preset, mesh=None) -> list[str]  # one-line warnings, nothing refused
    list_presets() -> list[tuple[str, str]]          # (name, description) of the built-ins
    resolve_vertex_params(preset, mesh, dt) -> VertexParams
    resolve_point(preset, mesh, p) -> (3,) float64
    resolve_length(preset, mesh, value) -> float

Every failure is an :class:`~burnbake.errors.InputError` with one line
``<file>: <dotted.key>: <what was expected>, got <value>``.
"""

import difflib
import fnmatch
import hashlib
import json
import math
import re
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Sequence

import numpy as np
import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    StrictBool,
    StrictStr,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

from burnbake import config
from burnbake.errors import InputError

_INT32_MAX = 2**31 - 1
# Cells along one OBB axis at most (MODEL §5): 64³ blocks is already more than a game asks for,
# and block_size is capped to it (preset_warnings says when).
_MAX_CELLS = 64
_PRESET_SUFFIXES = (".yaml", ".yml")


# --------------------------------------------------------------------------------------------
# Value formatting for messages


def _fmt(value: Any, budget: int = 60) -> str:
    """A short one-line rendering of a YAML value for "got ..." (bounded even for huge inputs)."""
    out: list[str] = []
    used = [0]

    def emit(s: str) -> bool:
        out.append(s)
        used[0] += len(s)
        return used[0] < budget

    def walk(v: Any) -> bool:
        if v is None:
            return emit("null")
        if isinstance(v, bool):
            return emit("true" if v else "false")
        if isinstance(v, (int, float)):
            return emit(repr(v))
        if isinstance(v, str):
            return emit(repr(v))
        if isinstance(v, (list, tuple)):
            if not emit("["):
                return False
            for i, item in enumerate(v):
                if (i and not emit(", ")) or not walk(item):
                    return False
            return emit("]")
        if isinstance(v, dict):
            if not emit("{"):
                return False
            for i, (k, item) in enumerate(v.items()):
                if (i and not emit(", ")) or not emit(f"{k}: ") or not walk(item):
                    return False
            return emit("}")
        return emit(repr(v))

    walk(value)
    text = " ".join("".join(out).split())  # one line, whatever the strings held
    return text if len(text) <= budget else text[: budget - 1] + "…"


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"a list {_fmt(value)}"
    return _fmt(value)


def _num_text(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


# --------------------------------------------------------------------------------------------
# Constrained types whose errors already say the whole allowed range


def _range_text(lo, hi, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{_num_text(lo)}, {_num_text(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_num_text(lo)}"
    return f"{'<' if hi_open else '<='} {_num_text(hi)}"


def _bounded(base: type, lo=None, hi=None, *, lo_open=False, hi_open=False):
    what = "an integer" if base is int else "a number"
    allowed = _range_text(lo, hi, lo_open, hi_open) if (lo is not None or hi is not None) else ""

    def check(v):
        bad = (
            (lo is not None and (v <= lo if lo_open else v < lo))
            or (hi is not None and (v >= hi if hi_open else v > hi))
        )
        if bad:
            raise PydanticCustomError(
                "out_of_range", "expected {what} {allowed}, got {got}",
                {"what": what, "allowed": allowed, "got": _fmt(v)},
            )
        return v

    return Annotated[base, Strict(), AfterValidator(check)]


Finite = _bounded(float)
NonNeg = _bounded(float, 0.0)
Positive = _bounded(float, 0.0, lo_open=True)
Unit = _bounded(float, 0.0, 1.0)
Open01 = _bounded(float, 0.0, 1.0, lo_open=True, hi_open=True)


def _triple(labels: str, note: str = "", what: str = "numbers"):
    def check(v):
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise PydanticCustomError(
                "triple", "expected a list of 3 {what} [{labels}]{note}, got {got}",
                {"what": what, "labels": labels, "note": note, "got": _fmt(v)},
            )
        return v

    return BeforeValidator(check)


Vec3 = Annotated[tuple[Finite, Finite, Finite], _triple("x, y, z")]
Color = Annotated[tuple[Unit, Unit, Unit], _triple("r, g, b", " in [0, 1]")]
_Cells = _bounded(int, 1, _MAX_CELLS)
Cells3 = Annotated[tuple[_Cells, _Cells, _Cells], _triple("nx, ny, nz", f" in [1, {_MAX_CELLS}]", "integers")]


# --------------------------------------------------------------------------------------------
# The schema


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _unwrap(tp: Any) -> Any:
    """Annotated / Optional / tuple[X, ...] → X (the type a loc part descends into)."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        elif origin is tuple and len(typing.get_args(tp)) == 2 and typing.get_args(tp)[1] is Ellipsis:
            tp = typing.get_args(tp)[0]
        else:
            return tp


def _exclusive(data: dict, keep: str, other: str) -> dict:
    """One of a pair (``keep`` has the default); setting ``other`` clears ``keep``."""
    a, b = data.get(keep), data.get(other)
    if a is not None and b is not None:
        raise PydanticCustomError(
            "exclusive", "expected only one of {keep} and {other}, got {keep}: {a} and {other}: {b}",
            {"keep": keep, "other": other, "a": _fmt(a), "b": _fmt(b)},
        )
    if b is not None:
        return {**data, keep: None}
    if keep in data and a is None:
        raise PydanticCustomError(
            "exclusive", "expected one of {keep} or {other} to be set, got null for both",
            {"keep": keep, "other": other},
        )
    return data


class _Base(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    # (key with the default, key that clears it when set): a mutually exclusive pair
    exclusive_pair: ClassVar[tuple[str, str] | None] = None

    @model_validator(mode="before")
    @classmethod
    def _prepare(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        # An empty section (`heat:` with its lines commented out) reads as null: use the defaults.
        data = {
            k: v for k, v in data.items()
            if not (v is None and k in cls.model_fields and cls._null_means_default(k))
        }
        if cls.exclusive_pair:
            data = _exclusive(data, *cls.exclusive_pair)
        return data

    @classmethod
    def _null_means_default(cls, key: str) -> bool:
        ann = cls.model_fields[key].annotation
        origin = typing.get_origin(ann)
        return _is_model(ann) or (origin is tuple and typing.get_args(ann)[-1] is Ellipsis)


class Spawn(_Base):
    """New heat sources with ``spread: multi`` (MODEL §2)."""

    interval: Positive = 1.0  # s between new sources
    min_spacing: NonNeg = 0.15  # D (relative) between sources
    max_sources: _bounded(int, 1, 1024) = 8


class Irregularity(_Base):
    """The irregular term A·(sin(πΘ/Δr) + sin(πΘ)) of the heat boundary (MODEL §2)."""

    amplitude: NonNeg = 1.0  # A
    frequency: NonNeg = 0.0  # per D; 0 = white-noise Θ


class Heat(_Base):
    exclusive_pair = ("spread_speed", "delta_r")

    heat_index: Positive = 40.0  # ψ (relative: ψ_rel, ψ = ψ_rel / D²)
    spread_speed: Positive | None = 0.1  # D/s (relative); Δr = spread_speed · √ψ_rel · dt
    delta_r: Positive | None = None  # Δr per step
    metric: Literal["euclidean", "surface"] = "euclidean"
    spread: Literal["single", "multi"] = "single"
    spawn: Spawn = Field(default_factory=Spawn)
    irregularity: Irregularity = Field(default_factory=Irregularity)
    sources: tuple[Vec3, ...] = Field(default=(), max_length=1024)


class Burn(_Base):
    exclusive_pair = ("burn_time", "flammability")

    flammability: _bounded(int, 0, _INT32_MAX) | None = None  # L in steps
    burn_time: NonNeg | None = 3.0  # s; L = round(burn_time / dt); 0 = INERT
    ignition_delay: NonNeg = 0.3  # s in READY before BURNING
    cooldown: Positive = 3.0  # s from BURNT to cold
    ember_temperature: Unit = 0.4


class Deform(_Base):
    displacement_scale: Open01 = 0.3  # β
    density: Open01 = 0.5  # ρ
    bond_strength: Open01 = 0.5  # φ
    meltability: Open01 = 0.005  # ε
    t_max: Open01 = 0.5
    gravity: Positive = 1.0  # relative: D/s²; absolute: units/s²
    floor: Literal["auto", "none"] = "auto"


class Structure(_Base):
    """Blocks: structural deformation (MODEL §5) and surface removal (MODEL §6)."""

    exclusive_pair = ("blocks", "block_size")

    enabled: StrictBool = True  # false: no blocks, so no tilting and no removal; the welded mesh as is
    blocks: Cells3 | None = (6, 6, 6)  # cells along the OBB's axes
    # cell edge, D (relative) or scene units; cells per axis = extent / block_size, capped at 64
    block_size: Positive | None = None
    rotation: Literal["weighted", "random"] = "weighted"  # consumed side drops (paper) | random axis
    rotation_scale: Positive = 0.3  # γ: angle = k·γρπ / (N_b·M_b) per step
    propagation: Unit = 0.25  # share of a neighbour's rotation passed on each step
    skinning: Literal["trilinear", "rigid"] = "trilinear"  # blended, no cracks | per block (paper)
    topology: Literal["constant", "varying"] = "constant"  # split per block | welded, faces per frame
    removal: StrictBool = True  # remove burnt-out blocks (MODEL §6)
    guide_color: Color = (0.2, 0.6, 1.0)  # the /Burn/Blocks guide cubes


_Count = _bounded(int, 0, 1_000_000)


class ParticlePool(_Base):
    """What fire and smoke share (MODEL §8): a fixed pool moving by
    v += (buoyancy·up + turbulence·curl_noise(x, t) − drag·v)·dt. Lengths in D and speeds in D/s
    when relative. No defaults here: Fire and Smoke each give their own (same types)."""

    count: _Count  # pool size; 0 = no instancer
    lifetime: Positive  # s, the mean
    lifetime_jitter: Unit  # each particle lives lifetime·(1 ± jitter·u)
    size: Positive  # D: a diameter
    offset: NonNeg  # D: spawn distance off the surface along the normal
    speed: NonNeg  # D/s: initial speed along the normal
    buoyancy: NonNeg  # D/s² along up
    turbulence: NonNeg  # D/s²: curl-noise strength
    noise_frequency: Positive  # per D
    noise_speed: NonNeg  # 1/s: how fast the noise field drifts
    drag: NonNeg  # 1/s


class Fire(ParticlePool):
    # The paper's 3000 flames: short-lived, quick to rise, rising then shrinking (size is the peak).
    count: _Count = 3000
    lifetime: Positive = 0.8
    lifetime_jitter: Unit = 0.3
    size: Positive = 0.03
    offset: NonNeg = 0.005
    speed: NonNeg = 0.05
    buoyancy: NonNeg = 0.8
    turbulence: NonNeg = 0.4
    noise_frequency: Positive = 4.0
    noise_speed: NonNeg = 0.5
    drag: NonNeg = 2.0
    smoke_handoff: Unit = 0.3  # probability a dying fire particle becomes smoke
    respawn: Positive = 4.0  # per lifetime: a dead slot respawns with probability respawn·dt/lifetime


class Smoke(ParticlePool):
    # The paper's 1800: slower, longer-lived, larger, growing and fading.
    count: _Count = 1800
    lifetime: Positive = 3.0
    lifetime_jitter: Unit = 0.3
    size: Positive = 0.04  # diameter at birth
    offset: NonNeg = 0.01
    speed: NonNeg = 0.02
    buoyancy: NonNeg = 0.3
    turbulence: NonNeg = 0.12  # under half the buoyancy: smoke never sinks
    noise_frequency: Positive = 2.0
    noise_speed: NonNeg = 0.3
    drag: NonNeg = 1.0
    growth: NonNeg = 2.0  # diameter at death = size·(1 + growth)
    opacity: Unit = 0.6  # at birth, fading to 0 at death
    smolder_rate: NonNeg = 0.5  # 1/s: chance per second a dead slot respawns over cooling BURNT surface


class Particles(_Base):
    """Procedural fire and smoke (MODEL §8)."""

    wind: Vec3 = (0.0, 0.0, 0.0)  # D/s (relative), added to both pools' motion
    fire: Fire = Field(default_factory=Fire)
    smoke: Smoke = Field(default_factory=Smoke)


class Refine(_Base):
    max_edge: Positive | None = 0.03  # D (relative); null = off


class Look(_Base):
    base_color: Color = (0.55, 0.36, 0.20)
    char_color: Color = (0.05, 0.04, 0.035)
    ember_color: Color = (1.0, 0.38, 0.08)
    roughness: Unit = 0.8


class Box(_Base):
    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self):
        if any(a > b for a, b in zip(self.min, self.max)):
            raise PydanticCustomError(
                "box_order", "expected min <= max on every axis, got min {lo} and max {hi}",
                {"lo": _fmt(list(self.min)), "hi": _fmt(list(self.max))},
            )
        return self


class Sphere(_Base):
    center: Vec3
    radius: Positive


class VertexColorSelector(_Base):
    channel: Literal["r", "g", "b", "a"]
    min: Unit = 0.0
    max: Unit = 1.0

    @model_validator(mode="after")
    def _ordered(self):
        if self.min > self.max:
            raise PydanticCustomError(
                "range_order", "expected min <= max, got min {lo} and max {hi}",
                {"lo": _fmt(self.min), "hi": _fmt(self.max)},
            )
        return self


_SET_KEYS = ("flammability", "burn_time", "meltability", "displacement_scale", "density", "bond_strength",
             "rotation_scale")


class RegionSet(_Base):
    """What a region overrides (MODEL §7); unset values keep the preset's."""

    flammability: _bounded(int, 0, _INT32_MAX) | None = None
    burn_time: NonNeg | None = None
    meltability: Open01 | None = None
    displacement_scale: Open01 | None = None
    density: Open01 | None = None
    bond_strength: Open01 | None = None
    rotation_scale: Positive | None = None  # γ, averaged per block by the model like β, ρ, φ

    @model_validator(mode="after")
    def _some(self):
        if self.flammability is not None and self.burn_time is not None:
            raise PydanticCustomError(
                "exclusive", "expected only one of burn_time and flammability, got burn_time: {a} "
                "and flammability: {b}", {"a": _fmt(self.burn_time), "b": _fmt(self.flammability)},
            )
        if all(getattr(self, k) is None for k in _SET_KEYS):
            raise PydanticCustomError(
                "empty_set", "expected at least one of {keys}, got none", {"keys": ", ".join(_SET_KEYS)}
            )
        return self


_SELECTORS = ("box", "sphere", "material", "vertex_color")


class Region(_Base):
    name: StrictStr | None = None
    box: Box | None = None
    sphere: Sphere | None = None
    material: Annotated[StrictStr, Field(min_length=1)] | None = None  # fnmatch pattern
    vertex_color: VertexColorSelector | None = None
    set: RegionSet

    @model_validator(mode="after")
    def _one_selector(self):
        chosen = [k for k in _SELECTORS if getattr(self, k) is not None]
        if len(chosen) != 1:
            raise PydanticCustomError(
                "selector", "expected exactly one selector ({all}), got {n}{which}",
                {"all": ", ".join(_SELECTORS), "n": len(chosen),
                 "which": f": {', '.join(chosen)}" if chosen else ""},
            )
        return self


class Preset(_Base):
    """A fully resolved preset (every value explicit); frozen."""

    name: StrictStr = "default"
    description: StrictStr = ""
    units: Literal["relative", "absolute"] = "relative"
    substeps: _bounded(int, 1, 64) = 2
    heat: Heat = Field(default_factory=Heat)
    burn: Burn = Field(default_factory=Burn)
    deform: Deform = Field(default_factory=Deform)
    structure: Structure = Field(default_factory=Structure)
    particles: Particles = Field(default_factory=Particles)
    refine: Refine = Field(default_factory=Refine)
    look: Look = Field(default_factory=Look)
    regions: tuple[Region, ...] = Field(default=(), max_length=1024)

    # Where it was loaded from, for messages; not part of the value (eq, hash, dump ignore it).
    _source: str = PrivateAttr(default="")

    @model_validator(mode="after")
    def _front_follows_distance(self):
        a, psi = self.heat.irregularity.amplitude, self.heat.heat_index
        if self.units == "relative" and a > 0 and psi < 2 * a:
            raise PydanticCustomError(
                "front", "expected heat_index >= 2 * heat.irregularity.amplitude ({lim}) with relative "
                "units, got {psi}: the front would not follow distance at all (MODEL §2; aim for "
                ">= 8 * amplitude)", {"lim": _num_text(2 * a), "psi": _fmt(psi), "key": "heat.heat_index"},
            )
        return self

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Preset):
            return NotImplemented
        return self.model_dump() == other.model_dump()

    @property
    def source(self) -> str:
        """The file the preset came from ("wood.yaml", a path), or "preset '<name>'"."""
        return self._source or f"preset '{self.name}'"

    def canonical_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

    def hash(self) -> str:
        """sha256 hex of the canonical JSON of every resolved value (name and description included)."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()


# --------------------------------------------------------------------------------------------
# YAML: a safe loader with limits


class _Refused(Exception):
    def __init__(self, message: str):
        self.message = message


class _PresetLoader(yaml.SafeLoader):
    """SafeLoader that refuses alias bombs, deep nesting, duplicate and non-text keys."""

    def __init__(self, stream):
        super().__init__(stream)
        self._aliases = 0
        self._nodes = 0
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > config.MAX_PRESET_ALIASES:
                mark = self.peek_event().start_mark
                raise _Refused(
                    f"line {mark.line + 1}: expected at most {config.MAX_PRESET_ALIASES} YAML aliases "
                    "(alias bombs are refused), got more"
                )
            return super().compose_node(parent, index)
        self._nodes += 1
        self._depth += 1
        if self._nodes > config.MAX_PRESET_NODES:
            raise _Refused(f"expected at most {config.MAX_PRESET_NODES} YAML values, got more")
        if self._depth > config.MAX_PRESET_DEPTH:
            mark = self.peek_event().start_mark
            raise _Refused(f"line {mark.line + 1}: expected nesting at most {config.MAX_PRESET_DEPTH} deep, got deeper")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            own = [k for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge"]
            self.flatten_mapping(node)  # merged (<<) pairs come first and may be overridden
            seen = set()
            for key_node, _ in node.value[len(node.value) - len(own):]:
                key = self.construct_object(key_node, deep=deep)
                if not isinstance(key, str):
                    raise yaml.constructor.ConstructorError(
                        None, None, f"expected a text key, got {_fmt(key)}", key_node.start_mark
                    )
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key '{key}'", key_node.start_mark
                    )
                seen.add(key)
        return yaml.constructor.BaseConstructor.construct_mapping(self, node, deep=deep)


# PyYAML (YAML 1.1) reads 1e-3 as a string; a preset means a number.
_PresetLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _check_expansion(root) -> None:
    """Refuse a node graph that expands (aliases followed) past the node or depth limit, or loops."""
    weight: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()

    def children(node):
        if isinstance(node, yaml.MappingNode):
            return [n for pair in node.value for n in pair]
        if isinstance(node, yaml.SequenceNode):
            return node.value
        return []

    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if done:
            on_path.discard(nid)
            kids = children(node)
            weight[nid] = 1 + sum(weight[id(k)] for k in kids)
            depth[nid] = 1 + max((depth[id(k)] for k in kids), default=0)
            if weight[nid] > config.MAX_PRESET_NODES:
                raise _Refused(f"expected at most {config.MAX_PRESET_NODES} YAML values after aliases, got more")
            if depth[nid] > config.MAX_PRESET_DEPTH:
                raise _Refused(f"expected nesting at most {config.MAX_PRESET_DEPTH} deep after aliases, got deeper")
            continue
        if nid in weight:
            continue
        on_path.add(nid)
        stack.append((node, True))
        for kid in children(node):
            if id(kid) in on_path:
                raise _Refused(f"line {kid.start_mark.line + 1}: expected no recursive YAML alias, got one")
            if id(kid) not in weight:
                stack.append((kid, False))


def _parse_yaml(text: str, where: str) -> Any:
    loader = None
    try:
        loader = _PresetLoader(text)  # the reader already refuses control characters
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node)
        return loader.construct_document(node)
    except _Refused as e:
        raise InputError(where, e.message) from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        what = e.problem or e.context or "malformed YAML"
        syntax = isinstance(e, (yaml.scanner.ScannerError, yaml.parser.ParserError))
        kind = "YAML syntax error" if syntax else "YAML error"
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise InputError(where, " ".join(f"{kind}{at}: {what}".split())) from None
    except yaml.YAMLError as e:
        raise InputError(where, " ".join(f"YAML error: {e}".split())) from None
    except RecursionError:
        raise InputError(where, f"expected nesting at most {config.MAX_PRESET_DEPTH} deep, got deeper") from None
    finally:
        if loader is not None:
            loader.dispose()


def _tree_copy(v: Any) -> Any:
    """Copy dicts and lists without sharing (YAML aliases share; an override must not edit both)."""
    if isinstance(v, dict):
        return {k: _tree_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_tree_copy(x) for x in v]
    return v


# --------------------------------------------------------------------------------------------
# Reading a spec


def builtin_presets() -> list[str]:
    """Names of the built-in presets, sorted."""
    root = resources.files("burnbake.presets")
    return sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))


def _size_text(n: int) -> str:
    return f"{n >> 20} MiB" if n and n % (1 << 20) == 0 else f"{n} bytes"


def _too_big(where: str, size: int | None) -> InputError:
    got = f"{size / (1 << 20):.1f} MiB ({size} bytes)" if size is not None else "more"
    return InputError(where, f"expected a preset of at most {_size_text(config.MAX_PRESET_BYTES)}, got {got}")


def _read_spec(spec: "str | Path") -> tuple[str, str, str]:
    """(label for messages, default name, text)."""
    names = builtin_presets()
    limit = config.MAX_PRESET_BYTES
    if isinstance(spec, str) and spec in names:
        label = f"{spec}.yaml"
        data = (resources.files("burnbake.presets") / label).read_bytes()
        if len(data) > limit:
            raise _too_big(label, len(data))
        stem = spec
    else:
        label = str(spec)
        path = Path(spec)
        if not path.exists():
            if path.suffix.lower() in _PRESET_SUFFIXES or "/" in label or "\\" in label:
                raise InputError(label, "expected an existing preset file, got no such file")
            close = difflib.get_close_matches(label, names, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise InputError(
                label, f"unknown preset{hint}: expected a built-in preset ({', '.join(names)}) "
                "or a path to a .yaml/.yml file"
            )
        if path.is_dir():
            raise InputError(label, "expected a .yaml/.yml preset file, got a folder")
        if path.suffix.lower() not in _PRESET_SUFFIXES:
            raise InputError(label, f"expected a .yaml/.yml preset file, got '{path.suffix or path.name}'")
        try:
            size = path.stat().st_size
            if size > limit:
                raise _too_big(label, size)
            with open(path, "rb") as f:
                data = f.read(limit + 1)  # the file may have grown, or not be a regular file
        except OSError as e:
            raise InputError(label, f"expected a readable file, got {e.strerror or e}") from None
        if len(data) > limit:
            raise _too_big(label, None)
        stem = path.stem
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(label, f"expected UTF-8 text, got an undecodable byte at offset {e.start}") from None
    return label, stem, text


# --------------------------------------------------------------------------------------------
# --set overrides

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_PAIRS = {"burn_time": "flammability", "flammability": "burn_time",
          "spread_speed": "delta_r", "delta_r": "spread_speed",
          "blocks": "block_size", "block_size": "blocks"}


def _dotted(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _parse_key(key: str) -> tuple | None:
    parts: list[Any] = []
    for seg in key.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            return None
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(parts)


def _apply_override(raw: dict, item: str, done: list[tuple]) -> tuple:
    """Set one ``key.path=value`` in ``raw``; returns the path. ``done``: earlier overrides' paths."""
    if not isinstance(item, str) or "=" not in item:
        raise InputError("--set", f"expected key.path=value, got {_fmt(item)}")
    key, text = item.split("=", 1)
    key = key.strip()
    path = _parse_key(key)
    if not path:
        raise InputError(
            "--set", f"expected key.path=value with a dotted key like heat.spread_speed, got {_fmt(item)}"
        )
    where = f"--set {_dotted(path)}"
    value = _tree_copy(_parse_yaml(text, where))

    node: Any = raw
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        here = _dotted(path[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                n = len(node) if isinstance(node, list) else 0
                raise InputError(where, f"{_dotted(path[:i])} has {n} entries, expected an index below {n}, got {part}")
            child = node[part]
        else:
            if not isinstance(node, dict):
                raise InputError(where, f"{_dotted(path[:i]) or 'the preset'} is not a mapping")
            child = node.get(part)
            if child is None:
                child = [] if isinstance(nxt, int) else {}
                node[part] = child
        if isinstance(nxt, int) and not isinstance(child, list):
            raise InputError(where, f"expected {here} to be a list, got {_kind(child)}")
        if isinstance(nxt, str) and not isinstance(child, dict):
            raise InputError(where, f"expected {here} to be a mapping, got {_kind(child)}")
        node = child

    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            n = len(node) if isinstance(node, list) else 0
            raise InputError(where, f"{_dotted(path[:-1])} has {n} entries, expected an index below {n}, got {last}")
        node[last] = value
    else:
        node[last] = value
        partner = _PAIRS.get(last)
        if partner is not None and value is not None and node.get(partner) is not None:
            partner_path = path[:-1] + (partner,)
            if partner_path in done:
                raise InputError(
                    where, f"expected only one of --set {_dotted(path)} and --set {_dotted(partner_path)}, got both"
                )
            del node[partner]  # the override wins over the file's choice of the pair
    return path


# --------------------------------------------------------------------------------------------
# ValidationError → one line

_EXPECTED = {
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "finite_number": "expected a finite number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "string_type": "expected a string",
    "string_too_short": "expected a non-empty string",
    "model_type": "expected a mapping of keys",
    "model_attributes_type": "expected a mapping of keys",
    "dict_type": "expected a mapping of keys",
    "tuple_type": "expected a list",
    "list_type": "expected a list",
    "bool_type": "expected true or false",
}


def _model_at(loc: Sequence[Any]) -> type[BaseModel] | None:
    tp: Any = Preset
    for part in loc:
        if isinstance(part, int):
            continue  # already descended into the element type
        field = tp.model_fields.get(part) if _is_model(tp) else None
        if field is None:
            return None
        tp = _unwrap(field.annotation)
    return tp if _is_model(tp) else None


def _error_message(err: dict) -> tuple[tuple, str]:
    loc, kind, ctx = tuple(err["loc"]), err["type"], err.get("ctx") or {}
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1])
        allowed = list(model.model_fields) if model else []
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1, cutoff=0.6)
        if close:
            return loc, f"unknown key (did you mean '{close[0]}'?)"
        return loc, f"unknown key (expected one of: {', '.join(allowed)})"
    if kind == "missing":
        return loc, "expected this key, got nothing (it is required)"
    if "key" in ctx:  # a cross-field check that names its own key
        return tuple(ctx["key"].split(".")), err["msg"]
    if kind in ("out_of_range", "triple", "exclusive", "box_order", "range_order", "empty_set",
                "selector", "front"):
        return loc, err["msg"]
    got = _fmt(err.get("input"))
    if kind == "literal_error":
        return loc, f"expected {ctx.get('expected')}, got {got}"
    if kind == "too_long":
        return loc, f"expected at most {ctx.get('max_length')} items, got {ctx.get('actual_length')}"
    if kind in _EXPECTED:
        return loc, f"{_EXPECTED[kind]}, got {got}"
    msg = err["msg"]
    return loc, f"{msg[:1].lower()}{msg[1:]}, got {got}"


def _to_input_error(exc: ValidationError, label: str, overrides: Sequence[tuple]) -> InputError:
    errors = exc.errors(include_url=False)
    err = errors[0]
    if err["type"] == "missing":  # a misspelt key explains the missing one better: "mn" for "min"
        parent = tuple(err["loc"][:-1])
        err = next((e for e in errors if e["type"] == "extra_forbidden" and tuple(e["loc"][:-1]) == parent), err)
    loc, message = _error_message(err)
    for path in reversed(overrides):
        if loc[: len(path)] == path:
            rest = _dotted(loc) if len(loc) > len(path) else ""
            return InputError(f"--set {_dotted(path)}", f"{rest}: {message}" if rest else message)
    return InputError(f"{label}: {_dotted(loc)}" if loc else label, message)


# --------------------------------------------------------------------------------------------
# Public: load, dump, list, warn


def load_preset(spec: "str | Path", overrides: Sequence[str] = ()) -> Preset:
    """Load a built-in preset by name (wood, paper, …) or a .yaml/.yml file, then apply ``--set``
    overrides (``key.path=value``, value parsed as YAML) and validate.

    Raises InputError (one line naming the file and key) for anything it cannot use.
    """
    if isinstance(overrides, str):
        overrides = (overrides,)
    label, stem, text = _read_spec(spec)
    raw = _parse_yaml(text, label)
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise InputError(label, f"expected a mapping of preset keys at the top level, got {_kind(raw)}")
    raw = _tree_copy(raw)
    done: list[tuple] = []
    for item in overrides:
        done.append(_apply_override(raw, item, done))
    raw.setdefault("name", stem)
    try:
        preset = Preset.model_validate(raw)
    except ValidationError as e:
        raise _to_input_error(e, label, done) from None
    except RecursionError:
        raise InputError(label, "expected a preset nested at most a few levels deep") from None
    preset._source = label
    return preset


class _Dumper(yaml.SafeDumper):
    pass


def _represent_list(dumper, data):
    flow = all(not isinstance(x, (dict, list)) for x in data)  # [x, y, z] on one line
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def preset_yaml(preset: Preset) -> str:
    """The full resolved preset as YAML, defaults included; load_preset of it gives an equal Preset."""
    data = preset.model_dump(mode="json")
    # Region keys that are unset are left out (null would read the same; this is easier to read).
    data["regions"] = [
        {k: ({sk: sv for sk, sv in v.items() if sv is not None} if k == "set" else v)
         for k, v in region.items() if v is not None}
        for region in data["regions"]
    ]
    header = (
        f"# burnbake preset '{preset.name}', resolved: every value explicit\n"
        f"# sha256 {preset.hash()}\n"
    )
    return header + yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100)


def list_presets() -> list[tuple[str, str]]:
    """(name, description) of each built-in preset, sorted by name."""
    return [(p.name, p.description) for p in (load_preset(n) for n in builtin_presets())]


def preset_warnings(preset: Preset, mesh: Any = None) -> list[str]:
    """One-line warnings about settings that are legal but probably not meant. With ``mesh``,
    absolute-unit settings are checked against its size too."""
    out: list[str] = []
    src = preset.source
    heat = preset.heat
    a = heat.irregularity.amplitude
    psi_rel = heat.heat_index if preset.units == "relative" else (
        heat.heat_index * float(mesh.diagonal) ** 2 if mesh is not None else None
    )
    if psi_rel is not None and a > 0:
        scaled = "" if preset.units == "relative" else f" (ψ·D² = {psi_rel:.3g} on this mesh)"
        if psi_rel < 2 * a:
            out.append(
                f"{src}: heat.heat_index: {heat.heat_index:g}{scaled} is below 2 × heat.irregularity.amplitude "
                f"({2 * a:g}): the front would not follow distance at all"
            )
        elif psi_rel < 8 * a:
            out.append(
                f"{src}: heat.heat_index: {heat.heat_index:g}{scaled} is below 8 × heat.irregularity.amplitude "
                f"({8 * a:g}): the irregular term (up to 2A) outweighs distance over much of the object, so the "
                "front stops following distance; raise heat_index or lower amplitude (MODEL §2)"
            )
    if preset.units == "relative":
        for i, s in enumerate(heat.sources):
            if any(c < 0 or c > 1 for c in s):
                out.append(
                    f"{src}: heat.sources[{i}]: {_fmt(list(s))} lies outside the bounding box (fractions 0..1 "
                    "per axis); it snaps to the nearest vertex"
                )
    if heat.spread == "multi" and heat.spawn.max_sources <= max(1, len(heat.sources)):
        out.append(
            f"{src}: heat.spawn.max_sources: {heat.spawn.max_sources} with spread: multi leaves no room for "
            "new sources"
        )
    st = preset.structure
    if st.enabled and st.block_size is not None:
        # No OBB extent exceeds D, so D / block_size bounds the cells along every axis. Relative
        # units need no mesh: D / (block_size·D).
        d = 1.0 if preset.units == "relative" else (float(mesh.diagonal) if mesh is not None else None)
        if d is not None and d / st.block_size > _MAX_CELLS:
            on = "" if preset.units == "relative" else f" on this mesh (D = {d:.3g})"
            out.append(
                f"{src}: structure.block_size: {st.block_size:g}{on} gives up to {d / st.block_size:.0f} "
                f"cells along an axis; any axis over {_MAX_CELLS} is capped at {_MAX_CELLS} (larger cells there)"
            )
    return out


# --------------------------------------------------------------------------------------------
# Resolving to per-vertex constants


@dataclass(frozen=True)
class VertexParams:
    """Per-vertex constants after regions (MODEL §7). V = number of rest-mesh vertices.

    flammability:       (V,) int32   L0, steps; 0 = INERT
    meltability:        (V,) float32 ε (edge values are made from these by the model)
    displacement_scale: (V,) float32 β
    density:            (V,) float32 ρ
    bond_strength:      (V,) float32 φ
    rotation_scale:     (V,) float32 γ (the model averages it per block, like β, ρ, φ)
    region_of_vertex:   (V,) int16   index of the last region that set the vertex, -1 none
    """

    flammability: np.ndarray
    meltability: np.ndarray
    displacement_scale: np.ndarray
    density: np.ndarray
    bond_strength: np.ndarray
    rotation_scale: np.ndarray
    region_of_vertex: np.ndarray


def burn_steps(burn_time: float, dt: float) -> int:
    """L = round(burn_time / dt), half up; a burn_time > 0 never rounds to 0 (that would be INERT)."""
    if burn_time <= 0:
        return 0
    steps = math.floor(burn_time / dt + 0.5)
    return max(1, steps)


def _flammability(flammability: int | None, burn_time: float | None, dt: float, where: str) -> int:
    if flammability is not None:
        return int(flammability)
    steps = burn_steps(float(burn_time), dt)
    if steps > _INT32_MAX:
        raise InputError(where, f"expected a burn_time under {_INT32_MAX * dt:.6g} s at dt {dt:.6g} s, "
                                f"got {burn_time:g} ({steps} steps)")
    return steps


def _aabb(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(mesh.vertices, dtype=np.float64)
    return v.min(axis=0), v.max(axis=0)


def resolve_point(preset: Preset, mesh: Any, p: Sequence[float]) -> np.ndarray:
    """(3,) float64 absolute position of a preset position: an AABB fraction (relative) or as is."""
    q = np.asarray(p, dtype=np.float64).reshape(3)
    if preset.units == "absolute":
        return q.copy()
    lo, hi = _aabb(mesh)
    return lo + q * (hi - lo)


def resolve_length(preset: Preset, mesh: Any, value: float) -> float:
    """Absolute length of a preset length: value · D (relative) or as is."""
    return float(value) * float(mesh.diagonal) if preset.units == "relative" else float(value)


def _select(preset: Preset, mesh: Any, region: Region, i: int) -> np.ndarray:
    """(V,) bool: the vertices region ``i`` selects."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    tol = 1e-9 * float(mesh.diagonal)  # a box at fractions 0..1 must hold the extreme vertices
    where = f"{preset.source}: regions[{i}]"
    if region.box is not None:
        lo = resolve_point(preset, mesh, region.box.min) - tol
        hi = resolve_point(preset, mesh, region.box.max) + tol
        return np.all((v >= lo) & (v <= hi), axis=1)
    if region.sphere is not None:
        c = resolve_point(preset, mesh, region.sphere.center)
        r = resolve_length(preset, mesh, region.sphere.radius) + tol
        return np.einsum("ij,ij->i", v - c, v - c) <= r * r
    if region.material is not None:
        # A group answers to every name in its aliases (RestMesh.group_aliases: group, geometry,
        # material and node names) when the mesh has them, else to its group name.
        aliases = tuple(getattr(mesh, "group_aliases", ()) or ((n,) for n in mesh.group_names))
        hit = [g for g, names in enumerate(aliases)
               if any(fnmatch.fnmatchcase(n, region.material) for n in names)]
        if not hit:
            # every name once, in order; bare node indices ("0", "2") say nothing to a reader
            names = [n for n in dict.fromkeys(n for group in aliases for n in group) if not n.isdigit()]
            shown = ", ".join(repr(n) for n in names[:20])
            shown += f" … and {len(names) - 20} more" if len(names) > 20 else ""
            raise InputError(
                f"{where}.material",
                f"expected a pattern matching a material or group of {mesh.source}, got {_fmt(region.material)} "
                f"(available: {shown or 'none'})",
            )
        faces = np.asarray(mesh.faces)[np.isin(np.asarray(mesh.face_group), hit)]
        mask = np.zeros(len(v), dtype=bool)
        mask[faces.ravel()] = True
        return mask
    sel = region.vertex_color
    if mesh.vertex_color is None:
        raise InputError(
            f"{where}.vertex_color", f"expected a mesh with vertex colours, got {mesh.source} without any"
        )
    ch = np.asarray(mesh.vertex_color)[:, "rgba".index(sel.channel)]
    return (ch >= np.float32(sel.min)) & (ch <= np.float32(sel.max))


def resolve_vertex_params(preset: Preset, mesh: Any, dt: float) -> VertexParams:
    """Per-vertex L0, ε, β, ρ, φ, γ: the preset's values, then each region in order (later wins).

    ``mesh`` is a RestMesh (vertices, faces, face_group, group_names, vertex_color, source,
    diagonal); ``dt`` is the step in seconds (burn_time → L = round(burn_time / dt)).
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
    n = len(mesh.vertices)
    src = preset.source
    d = preset.deform
    L0 = _flammability(preset.burn.flammability, preset.burn.burn_time, dt, f"{src}: burn.burn_time")
    flammability = np.full(n, L0, dtype=np.int32)
    floats = {
        name: np.full(n, getattr(d, name), dtype=np.float32)
        for name in ("meltability", "displacement_scale", "density", "bond_strength")
    }
    floats["rotation_scale"] = np.full(n, preset.structure.rotation_scale, dtype=np.float32)
    region_of_vertex = np.full(n, -1, dtype=np.int16)
    for i, region in enumerate(preset.regions):
        mask = _select(preset, mesh, region, i)
        s = region.set
        if s.flammability is not None or s.burn_time is not None:
            where = f"{src}: regions[{i}].set.burn_time"
            flammability[mask] = _flammability(s.flammability, s.burn_time, dt, where)
        for name, arr in floats.items():
            value = getattr(s, name)
            if value is not None:
                arr[mask] = value
        region_of_vertex[mask] = i
    return VertexParams(flammability=flammability, region_of_vertex=region_of_vertex, **floats)
