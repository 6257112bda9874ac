"""The preset schema: pydantic models whose errors name the key and the allowed range,
and the value formatting the messages use."""



import hashlib
import json
import types
import typing
import warnings
from typing import Annotated, Any, ClassVar, Literal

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
    model_validator,
)
from pydantic_core import PydanticCustomError


_INT32_MAX = 2**31 - 1
# Cells along one OBB axis at most (MODEL §5): 64³ blocks is already more than a game asks for,
# and block_size is capped to it (preset_warnings says when).
_MAX_CELLS = 64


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
    if isinstance(x, float) and abs(x) >= 1e5 and x == int(x):
        return f"{x:.0e}".replace("e+0", "e").replace("e+", "e")  # 1e6, not 1e+06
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

    check.bounds = (lo, hi, lo_open, hi_open)  # for the tests that bake each key at its bounds
    return Annotated[base, Strict(), AfterValidator(check)]


# Every preset number has a finite range: the kernels compute in float32 and count steps in
# int32, so an unbounded key let 1e300 through to inf and NaN in the cache (issue 22). 1e6 is
# far past any setting a look asks for (in D, 1/s, per D, or scene units with absolute units);
# times are capped lower, 1e4 s, so that a time in steps (time / dt, dt down to 1/64,000 s at
# 1,000 fps and 64 substeps) stays an int32.
LARGEST = 1e6
LONGEST_S = 1e4
Finite = _bounded(float)
NonNeg = _bounded(float, 0.0, LARGEST)
Positive = _bounded(float, 0.0, LARGEST, lo_open=True)
Seconds = _bounded(float, 0.0, LONGEST_S)
PositiveSeconds = _bounded(float, 0.0, LONGEST_S, lo_open=True)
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

    interval: PositiveSeconds = 1.0  # s between new sources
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
    burn_time: Seconds | None = 3.0  # s; L = round(burn_time / dt); 0 = INERT
    ignition_delay: Seconds = 0.3  # s in READY before BURNING
    cooldown: PositiveSeconds = 3.0  # s from BURNT to cold
    ember_temperature: Unit = 0.4


class Deform(_Base):
    displacement_scale: Open01 = 0.3  # β
    density: Open01 = 0.5  # ρ
    bond_strength: Open01 = 0.5  # φ
    meltability: Open01 = 0.005  # ε
    t_max: Open01 = 0.5
    gravity: Positive = 1.0  # relative: D/s²; absolute: units/s²
    floor: Literal["auto", "none"] = "auto"
    # the melt flows (MODEL §4): how fast (1/s) a hot vertex is drawn down to its ring's sag,
    # the most it lengthens an edge (a fraction of the rest length), and the share of a sag the
    # floor stops that flows outward (pooling)
    viscosity: NonNeg = 30.0
    stretch: Positive = 1.0
    spread: NonNeg = 3.0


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
    # degrees a block may turn relative to a neighbour (each within half of it from rest)
    max_tilt: _bounded(float, 0.0, 180.0) = 30.0
    # support (MODEL §5.6): pieces rest on the floor or on what is below them, charred links
    # give way, pieces fall, tip and settle; false: the paper's blocks (removal never splits)
    support: StrictBool = True
    gravity: Positive = 20.0  # D/s² (relative) pieces fall at: ~40 is real gravity at 25 cm
    strength: Positive = 20.0  # how many times its own fresh weight a block holds up
    friction: NonNeg = 0.6  # Coulomb µ where pieces touch
    damping: NonNeg = 2.0  # 1/s on a piece's motion
    compaction: _bounded(float, 0.0, 0.95) = 0.9  # share of its height a burnt-out block loses
    guide_color: Color = (0.2, 0.6, 1.0)  # the /Burn/Blocks guide cubes


_Count = _bounded(int, 0, 1_000_000)


class ParticlePool(_Base):
    """What fire and smoke share (MODEL §8): a fixed pool moving by
    v += (buoyancy·up + turbulence·curl_noise(x, t) − drag·v)·dt. Lengths in D and speeds in D/s
    when relative. No defaults here: Fire and Smoke each give their own (same types)."""

    count: _Count  # pool size; 0 = no instancer
    lifetime: PositiveSeconds  # s, the mean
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
    lifetime: PositiveSeconds = 0.8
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
    density: NonNeg = 5000.0  # live flames per D² of burning surface (the pool caps them)


class Smoke(ParticlePool):
    # The paper's 1800: slower, longer-lived, larger, growing and fading.
    count: _Count = 1800
    lifetime: PositiveSeconds = 3.0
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
    smolder_rate: NonNeg = 300.0  # puffs a second per D² of cooling BURNT surface
    color: Color = (0.3, 0.3, 0.3)  # linear albedo: wood smoke's grey; plastic's soot is darker


# `schema` shadows BaseModel.schema (pydantic v1's deprecated method, not used here): the key
# the issue and users name, so keep it and silence the one warning defining it gives.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message='Field name "schema"', category=UserWarning)

    class Particles(_Base):
        """Procedural fire and smoke (MODEL §8)."""

        wind: Vec3 = (0.0, 0.0, 0.0)  # D/s (relative), added to both pools' motion
        fire: Fire = Field(default_factory=Fire)
        smoke: Smoke = Field(default_factory=Smoke)
        # how the cache stores the pools: PointInstancers (/Burn/Fire, /Burn/Smoke), Points of
        # the live particles (/Burn/FirePoints, /Burn/SmokePoints), or both (instancer proxy,
        # points render)
        schema: Literal["instancer", "points", "both"] = "both"


# The mesh's per-vertex primvars a cache can hold (io/usd/names.MESH_PRIMVARS; a test keeps
# the two equal: the schema does not import the writer).
MESH_PRIMVARS = ("displayColor", "burn:emission", "burn:temperature", "burn:char", "burn:state")
_MeshPrimvar = Literal["displayColor", "burn:emission", "burn:temperature", "burn:char",
                       "burn:state"]


def _unique(names):
    return tuple(dict.fromkeys(names))  # a name listed twice is written once


class Cache(_Base):
    """What the USD cache stores besides points, normals and topology (MODEL §10)."""

    primvars: Annotated[tuple[_MeshPrimvar, ...], AfterValidator(_unique)] = MESH_PRIMVARS
    velocities: StrictBool = True  # the mesh's velocities (units/s), for motion blur


class Refine(_Base):
    max_edge: Positive | None = 0.03  # D (relative); null = off


Kelvin = _bounded(float, 500.0, 10000.0)


def _kelvin_pair(v):
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v) and v[0] > v[1]:
        # (kinds the loader passes through as they are: their messages say the value)
        raise PydanticCustomError(
            "range_order", "expected [cold, hot] with cold <= hot, got {got}", {"got": _fmt(v)})
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise PydanticCustomError(
            "triple", "expected a list of 2 temperatures [cold, hot] in kelvin, got {got}",
            {"got": _fmt(v)})
    return v


KelvinPair = Annotated[tuple[Kelvin, Kelvin], BeforeValidator(_kelvin_pair)]


class Look(_Base):
    """The surface and the flames as a renderer sees them: albedo (displayColor: base → scorch
    → char → ash), glow (burn:emission: a blackbody ramp of temperature, a bright band where the
    surface catches, embers in the char), the flames' glow, and the normals' crease angle."""

    base_color: Color = (0.55, 0.36, 0.20)
    scorch_color: Color = (0.22, 0.11, 0.05)  # half-way through charring (browned)
    char_color: Color = (0.03, 0.025, 0.02)
    ash_color: Color = (0.40, 0.39, 0.37)
    ash_time: Seconds = 0.0  # s after burning out to full ash; 0 = never ashes
    char_spots: Unit = 0.3  # how patchily the char spreads (0 = evenly)
    char_by: _bounded(float, 0.05, 1.0) = 0.5  # share of the burn by which it is char-black
    spot_frequency: Positive = 12.0  # per D: size of the char spots
    roughness: Unit = 0.8
    glow_kelvin: KelvinPair = (900.0, 1500.0)  # blackbody hue at temperature 0+ and 1
    glow_intensity: NonNeg = 3.0  # emission luminance at temperature 1
    front_gain: NonNeg = 6.0  # extra glow where the surface has just caught, × the ramp
    front_time: PositiveSeconds = 0.1  # s: the bright band fades over this
    ember_coverage: Unit = 0.15  # share of the char that glows (in cracks)
    ember_frequency: Positive = 8.0  # per D: size of the ember pattern (the plates between cracks)
    ember_flicker: NonNeg = 1.5  # Hz: how fast the embers pulse
    ember_floor: Unit = 0.002  # glow of the black char between the cracks, × the ramp
    flame_kelvin: KelvinPair = (1100.0, 1900.0)  # flame hue from dying to just born
    flame_intensity: NonNeg = 6.0  # flame emission luminance at birth
    crease_angle: _bounded(float, 0.0, 180.0) = 40.0  # degrees: sharper edges keep hard normals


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
    burn_time: Seconds | None = None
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
    cache: Cache = Field(default_factory=Cache)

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


