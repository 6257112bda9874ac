"""A preset resolved for one mesh and one step: the one place a Preset becomes the model's numbers.

    refine_length(preset, mesh) -> the refinement's max edge in mesh units, or None
    resolve(preset, mesh, fps=, substeps=) -> Parameters

Everything after it (the Model's build, the simulation's heat sources, the particle pools)
reads Parameters, never the preset. Lengths are in the mesh's units (× D when preset.units is
"relative"), times in steps of dt, frequencies per unit of length (MODEL §1–8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from burnbake.base import config
from burnbake.inputs.preset import (VertexParams, resolve_length, resolve_point,
                                    resolve_vertex_params)
from burnbake.model.glow import glow_ramp
from burnbake.physics import look as LK
from burnbake.physics import particles as P
from burnbake.physics.blocks import ROTATION_RANDOM, ROTATION_WEIGHTED


@dataclass(frozen=True, eq=False)  # arrays inside: compared and hashed by identity
class Parameters:
    """Every value of a preset the model and the simulation read, for one mesh and one step.

    The step: dt (s), fps, substeps; diagonal D and length (D when relative, else 1) in mesh
    units; relative (β's reading, physics.vertex.step_vertex). vertex: the per-vertex values
    after regions (inputs.preset.VertexParams).
    Heat (MODEL §2): psi (ψ, 1/units²), delta_r (Δr per step), frequency (Θ's noise, per unit),
    amplitude (A); spread ("single" or "multi") and metric; sources (points in mesh units, the
    preset's ignition points); spawn_interval (steps), min_spacing (units), max_sources.
    Burn (§3): delay and cooldown (steps), ember (temperature).
    Deform (§4): t_max; gravity (units/s²); use_floor; viscosity (the share a step takes at full
    heat); stretch; melt_spread.
    Structure (§5–6): structure (blocks on); topology; block_counts, or block_size (units) when
    the preset gives one; rotation_mode (physics.blocks.ROTATION_*); propagation; rigid;
    removal; max_tilt (radians); support; support_params (physics.support's P_* tuple, scene
    units); guide_color (3,) float32.
    Look: crease_angle (degrees); base_color (3,) float32 (where the mesh has no colours);
    palette (3, 3) float32 scorch, char, ash; glow_ramp, flame_ramp (RAMP_SIZE, 3) float32;
    look (LOOK_COUNT,) float64 physics.look's constants; spot_frequency and ember_frequency
    (per unit: the look's noise).
    Particles (§8): fire_table, smoke_table (PARAM_COUNT,) float64 physics.particles' layout
    without the scene's entries (area unit, margin, floor: the model adds them);
    fire_count, smoke_count.
    """

    dt: float
    fps: float
    substeps: int
    diagonal: float
    length: float
    relative: bool
    vertex: VertexParams
    psi: float
    delta_r: float
    frequency: float
    amplitude: float
    spread: str
    metric: str
    sources: tuple
    spawn_interval: int
    min_spacing: float
    max_sources: int
    delay: int
    cooldown: int
    ember: float
    t_max: float
    gravity: float
    use_floor: bool
    viscosity: float
    stretch: float
    melt_spread: float
    structure: bool
    topology: str
    block_counts: tuple | None
    block_size: float | None
    rotation_mode: int
    propagation: float
    rigid: bool
    removal: bool
    max_tilt: float
    support: bool
    support_params: tuple
    guide_color: np.ndarray
    crease_angle: float
    base_color: np.ndarray
    palette: np.ndarray
    glow_ramp: np.ndarray
    flame_ramp: np.ndarray
    look: np.ndarray
    spot_frequency: float
    ember_frequency: float
    fire_table: np.ndarray
    smoke_table: np.ndarray
    fire_count: int
    smoke_count: int

    @property
    def particles(self) -> bool:
        """Whether there are particle slots (the interior test is built only then)."""
        return self.fire_count + self.smoke_count > 0


def refine_length(preset, mesh) -> float | None:
    """The refinement's max edge in mesh units (refine.max_edge), or None for no refinement."""
    if preset.refine.max_edge is None:
        return None
    return resolve_length(preset, mesh, preset.refine.max_edge)


def resolve(preset, mesh, *, fps: float, substeps: int) -> Parameters:
    """The preset's values for ``mesh`` (a RestMesh, refined already) and a step of
    1 / (fps · substeps) seconds."""
    dt = 1.0 / (fps * substeps)
    D = float(mesh.diagonal)
    relative = preset.units == "relative"
    length = D if relative else 1.0
    heat, burn, deform, st, look = (preset.heat, preset.burn, preset.deform, preset.structure,
                                    preset.look)
    if heat.delta_r is not None:
        delta_r = float(heat.delta_r)
    else:
        # the front reaches d when ψ d² = R², so a speed of s lengths per second is Δr = s √ψ_rel dt
        delta_r = float(heat.spread_speed) * math.sqrt(heat.heat_index) * dt
    fire_table, smoke_table = particle_tables(preset, D, dt)
    return Parameters(
        dt=dt, fps=float(fps), substeps=int(substeps), diagonal=D, length=length,
        relative=relative, vertex=resolve_vertex_params(preset, mesh, dt),
        psi=float(heat.heat_index / (length * length)), delta_r=delta_r,
        frequency=float(heat.irregularity.frequency / length),
        amplitude=float(heat.irregularity.amplitude), spread=heat.spread, metric=heat.metric,
        sources=tuple(resolve_point(preset, mesh, p) for p in heat.sources),
        spawn_interval=max(1, int(round(heat.spawn.interval / dt))),
        min_spacing=resolve_length(preset, mesh, heat.spawn.min_spacing),
        max_sources=int(heat.spawn.max_sources),
        delay=int(round(burn.ignition_delay / dt)),
        cooldown=max(1, int(round(burn.cooldown / dt))),
        ember=float(burn.ember_temperature),
        t_max=float(deform.t_max), gravity=float(deform.gravity) * length,
        use_floor=deform.floor != "none",
        # viscosity is a rate (1/s): the share a step takes is 1 − e^(−ν dt) at full heat
        viscosity=float(1.0 - math.exp(-deform.viscosity * dt)),
        stretch=float(deform.stretch), melt_spread=float(deform.spread),
        structure=bool(st.enabled), topology=st.topology,
        block_counts=None if st.blocks is None else tuple(st.blocks),
        block_size=None if st.block_size is None else float(st.block_size) * length,
        rotation_mode=ROTATION_RANDOM if st.rotation == "random" else ROTATION_WEIGHTED,
        propagation=float(st.propagation), rigid=st.skinning == "rigid",
        removal=bool(st.removal), max_tilt=math.radians(st.max_tilt), support=bool(st.support),
        support_params=(
            float(st.gravity) * length, float(st.friction), float(st.damping),
            float(st.strength), float(st.compaction), config.CRUSH_RATE, config.CONTACT_SLOP * D,
            config.CONTACT_LIFT * D, config.CONTACT_DEPTH * D,
            config.ASH_WEIGHT, float(config.CONTACT_ITERATIONS), config.ROLLING_DAMPING),
        guide_color=np.asarray(st.guide_color, np.float32),
        crease_angle=float(look.crease_angle),
        base_color=np.asarray(look.base_color, np.float32),
        palette=np.asarray([look.scorch_color, look.char_color, look.ash_color], np.float32),
        glow_ramp=glow_ramp(look.glow_kelvin, look.glow_intensity),
        flame_ramp=glow_ramp(look.flame_kelvin, look.flame_intensity),
        look=look_constants(look, dt, length),
        spot_frequency=float(look.spot_frequency / length),
        ember_frequency=float(look.ember_frequency / length),
        fire_table=fire_table, smoke_table=smoke_table,
        fire_count=int(preset.particles.fire.count),
        smoke_count=int(preset.particles.smoke.count),
    )


def look_constants(look, dt: float, length: float) -> np.ndarray:
    """(LOOK_COUNT,) float64 physics.look constants from a preset's Look: times in steps,
    frequencies per rest unit (length = D with relative units, else 1)."""
    c = np.zeros(LK.LOOK_COUNT, np.float64)
    c[LK.ASH_STEPS] = look.ash_time / dt
    c[LK.SPOTS] = look.char_spots
    c[LK.SPOT_FREQUENCY] = look.spot_frequency / length
    c[LK.FRONT_GAIN] = look.front_gain
    c[LK.FRONT_STEPS] = look.front_time / dt
    c[LK.EMBER_COVERAGE] = look.ember_coverage
    c[LK.EMBER_FREQUENCY] = look.ember_frequency / length
    c[LK.EMBER_RATE] = look.ember_flicker * dt
    c[LK.EMBER_FLOOR] = look.ember_floor
    c[LK.CHAR_BY] = look.char_by
    return c


def particle_tables(preset, diagonal: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(fire, smoke) (PARAM_COUNT,) float64 of preset.particles in absolute units: lengths,
    speeds and accelerations × D when preset.units is "relative" (noise frequencies, per D,
    ÷ D; densities and rates per D², ÷ D²), as given when "absolute". The scene's entries
    (AREA_UNIT … RIGID) are 0 here: ParticleParams.for_scene sets them."""
    length = float(diagonal) if preset.units == "relative" else 1.0
    cfg = preset.particles
    return (_pool_table(cfg.fire, cfg.wind, length, dt),
            _pool_table(cfg.smoke, cfg.wind, length, dt))


def _pool_table(pool, wind, length: float, dt: float) -> np.ndarray:
    """(PARAM_COUNT,) float64 for one preset pool (Fire or Smoke) in absolute units."""
    p = np.zeros(P.PARAM_COUNT, np.float64)
    p[P.LIFETIME] = pool.lifetime
    p[P.JITTER] = pool.lifetime_jitter
    p[P.SIZE] = pool.size * length
    p[P.OFFSET] = pool.offset * length
    p[P.SPEED] = pool.speed * length
    p[P.BUOYANCY] = pool.buoyancy * length
    p[P.TURBULENCE] = pool.turbulence * length
    p[P.FREQUENCY] = pool.noise_frequency / length  # per D → per unit
    p[P.NOISE_SPEED] = pool.noise_speed
    p[P.DRAG] = pool.drag
    p[P.WIND_X:P.WIND_X + 3] = np.asarray(wind, np.float64) * length
    p[P.HANDOFF] = getattr(pool, "smoke_handoff", 0.0)
    p[P.GROWTH] = getattr(pool, "growth", 0.0)
    p[P.OPACITY] = getattr(pool, "opacity", 0.0)
    p[P.DT] = dt
    p[P.COLOR_R:P.COLOR_R + 3] = getattr(pool, "color", (0.0, 0.0, 0.0))
    # per D² → per unit²
    p[P.SMOLDER_RATE] = getattr(pool, "smolder_rate", 0.0) / (length * length)
    p[P.DENSITY] = getattr(pool, "density", 0.0) / (length * length)
    return p
