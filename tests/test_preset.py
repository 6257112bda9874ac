"""Presets: schema, loading, messages, safety, and regions resolved to per-vertex constants."""

import hashlib
import os
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from burnbake.base import config
from burnbake.base.errors import InputError
from burnbake.inputs.preset import (
    Fire,
    ParticlePool,
    Particles,
    Preset,
    Smoke,
    Structure,
    VertexParams,
    builtin_presets,
    list_presets,
    load_preset,
    preset_warnings,
    preset_yaml,
    resolve_length,
    resolve_point,
    resolve_vertex_params,
)

BUILTINS = ["charcoal", "metal", "paper", "plastic", "wood"]


@dataclass
class StandInMesh:
    """The fields of burnbake.inputs.mesh.RestMesh that presets use."""

    vertices: np.ndarray
    faces: np.ndarray
    face_group: np.ndarray
    group_names: tuple
    vertex_color: np.ndarray | None
    source: str = "standin.obj"

    @property
    def diagonal(self) -> float:
        return float(np.linalg.norm(self.vertices.max(0) - self.vertices.min(0)))


def make_mesh(colors: bool = True) -> StandInMesh:
    # AABB (0,0,0)..(4,1,1); three triangles in three groups.
    vertices = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [3, 0, 0], [4, 0, 0], [4, 1, 1]], dtype=np.float64
    )
    faces = np.array([[0, 1, 2], [3, 4, 5], [1, 3, 2]], dtype=np.int32)
    face_group = np.array([0, 1, 2], dtype=np.int32)
    red = np.linspace(0.0, 1.0, 6, dtype=np.float32)
    vc = np.stack([red, 1 - red, np.zeros(6, np.float32), np.ones(6, np.float32)], axis=1) if colors else None
    return StandInMesh(vertices, faces, face_group, ("Wood", "Metal_Screw", "Metal_Bolt"), vc)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # presets load by relative path, so messages read "mine.yaml: ..."
    monkeypatch.delenv("BURNBAKE_PRESET_PATH", raising=False)  # names reach the built-ins only


def write(tmp_path: Path, text: str, name: str = "mine.yaml") -> Path:
    (tmp_path / name).write_text(text)
    return Path(name)


def load_text(tmp_path: Path, text: str, overrides=(), name: str = "mine.yaml") -> Preset:
    return load_preset(write(tmp_path, text, name), overrides)


def error_of(tmp_path: Path, text: str, overrides=(), name: str = "mine.yaml") -> str:
    """The one-line message of loading ``text``; asserts it is one line naming the file."""
    with pytest.raises(InputError) as info:
        load_text(tmp_path, text, overrides, name)
    msg = str(info.value)
    assert "\n" not in msg
    if not msg.startswith("--set "):
        assert name in msg
    assert info.value.exit_code == 2
    return msg


# ------------------------------------------------------------------------------ built-ins


def test_builtin_names():
    assert builtin_presets() == BUILTINS
    assert [n for n, _ in list_presets()] == BUILTINS
    assert all(desc for _, desc in list_presets())


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_loads_and_round_trips(name, tmp_path):
    preset = load_preset(name)
    assert preset.name == name
    assert preset.source == f"{name}.yaml"
    text = preset_yaml(preset)
    back = load_text(tmp_path, text, name="back.yaml")
    assert back == preset
    assert back.hash() == preset.hash()
    assert preset_warnings(preset) == []


def test_builtin_character():
    metal = load_preset("metal")
    assert metal.burn.burn_time == 0 and metal.burn.flammability is None
    assert metal.look.roughness == 0.35
    paper, wood = load_preset("paper"), load_preset("wood")
    assert paper.heat.spread_speed > wood.heat.spread_speed
    assert load_preset("plastic").deform.meltability > 5 * wood.deform.meltability
    assert load_preset("charcoal").burn.ember_temperature == 0.8


def test_round_trip_with_regions_and_nulls(tmp_path):
    preset = load_text(
        tmp_path,
        "refine: {max_edge: null}\nburn: {flammability: 12}\nheat: {delta_r: 0.01, sources: [[0.5, 0, 0.5]]}\n"
        "regions:\n"
        "  - {name: screws, material: 'Metal*', set: {flammability: 0, meltability: 0.01}}\n"
        "  - {sphere: {center: [1, 0, 0], radius: 0.2}, set: {burn_time: 0.5}}\n",
    )
    assert preset.refine.max_edge is None
    assert preset.burn.burn_time is None and preset.heat.spread_speed is None
    back = load_text(tmp_path, preset_yaml(preset), name="back.yaml")
    assert back == preset and back.hash() == preset.hash()


def test_a_file_with_any_key_is_defaults_named_by_stem(tmp_path):
    preset = load_text(tmp_path, "description: the defaults\n", name="blank.yaml")
    assert preset.name == "blank"
    assert (preset.model_dump(exclude={"name", "description"})
            == Preset().model_dump(exclude={"name", "description"}))
    # an empty section (its lines commented out) reads as null: defaults
    assert load_text(tmp_path, "heat:\nregions:\n").heat == Preset().heat


def test_exponent_without_dot_is_a_number(tmp_path):
    assert load_text(tmp_path, "deform: {meltability: 5e-3}").deform.meltability == 0.005


# ------------------------------------------------------------------------------ structure and particles


def test_structure_and_particles_defaults(tmp_path):
    st = Preset().structure
    assert isinstance(st, Structure)
    assert st.enabled is True and st.removal is True
    assert st.blocks == (6, 6, 6) and st.block_size is None
    assert (st.rotation, st.rotation_scale, st.propagation) == ("weighted", 0.3, 0.25)
    assert (st.skinning, st.topology, st.guide_color) == ("trilinear", "constant", (0.2, 0.6, 1.0))
    pa = Preset().particles
    assert isinstance(pa, Particles) and pa.wind == (0.0, 0.0, 0.0)
    fire, smoke = pa.fire, pa.smoke
    assert isinstance(fire, Fire) and isinstance(smoke, Smoke)
    assert isinstance(fire, ParticlePool) and isinstance(smoke, ParticlePool)
    assert fire.model_dump() == dict(
        count=3000, lifetime=0.8, lifetime_jitter=0.3, size=0.03, offset=0.005, speed=0.05, buoyancy=0.8,
        turbulence=0.4, noise_frequency=4.0, noise_speed=0.5, drag=2.0, smoke_handoff=0.3,
        density=5000.0,
    )
    assert smoke.model_dump() == dict(
        count=1800, lifetime=3.0, lifetime_jitter=0.3, size=0.04, offset=0.01, speed=0.02, buoyancy=0.3,
        turbulence=0.12, noise_frequency=2.0, noise_speed=0.3, drag=1.0, growth=2.0, opacity=0.6,
        smolder_rate=300.0, color=(0.3, 0.3, 0.3),
    )
    # one set of shared keys, typed alike in both pools, in the same order
    shared = list(ParticlePool.model_fields)
    for pool in (Fire, Smoke):
        assert list(pool.model_fields)[: len(shared)] == shared
        for k in shared:
            assert pool.model_fields[k].annotation == ParticlePool.model_fields[k].annotation
    # wood spells out the defaults; an empty section reads as the defaults
    wood = load_preset("wood")
    assert wood.structure == st and wood.particles == pa
    p = load_text(tmp_path, "structure:\nparticles:\n  fire:\n")
    assert p.structure == st and p.particles == pa
    # the new sections are part of the value
    assert load_preset("wood", ["particles.fire.count=10"]).hash() != wood.hash()
    assert load_preset("wood", ["structure.enabled=false"]).hash() != wood.hash()


def test_structure_and_particles_set(tmp_path):
    p = load_text(
        tmp_path,
        "structure: {enabled: false, blocks: [1, 64, 3], rotation: random, rotation_scale: 2, propagation: 1,\n"
        "            skinning: rigid, topology: varying, removal: false, guide_color: [0, 0, 0]}\n"
        "particles: {wind: [0.1, 0, -0.2], fire: {count: 0, smoke_handoff: 1},\n"
        "            smoke: {count: 1000000, growth: 0, opacity: 0, smolder_rate: 10}}\n",
    )
    st, pa = p.structure, p.particles
    assert st.enabled is False and st.removal is False and st.blocks == (1, 64, 3)
    assert (st.rotation, st.skinning, st.topology) == ("random", "rigid", "varying")
    assert st.rotation_scale == 2 and st.propagation == 1
    assert pa.wind == (0.1, 0.0, -0.2) and pa.fire.count == 0 and pa.fire.smoke_handoff == 1
    assert pa.fire.lifetime == 0.8  # the rest keep Fire's defaults ...
    assert pa.smoke.count == 1_000_000 and pa.smoke.lifetime == 3.0  # ... and Smoke's
    back = load_text(tmp_path, preset_yaml(p), name="back.yaml")
    assert back == p and back.hash() == p.hash()


def test_blocks_and_block_size_are_exclusive(tmp_path):
    p = load_text(tmp_path, "structure: {block_size: 0.05}")
    assert p.structure.block_size == 0.05 and p.structure.blocks is None
    msg = error_of(tmp_path, "structure: {blocks: [4, 4, 4], block_size: 0.05}")
    assert "structure:" in msg and "blocks: [4, 4, 4]" in msg and "block_size: 0.05" in msg
    assert "null for both" in error_of(tmp_path, "structure: {blocks: null}")
    # an override of one clears the file's choice of the other, either way round
    p = load_preset("wood", ["structure.block_size=0.05"])
    assert p.structure.block_size == 0.05 and p.structure.blocks is None
    p = load_text(tmp_path, "structure: {block_size: 0.05}", ["structure.blocks=[2, 3, 4]"])
    assert p.structure.blocks == (2, 3, 4) and p.structure.block_size is None
    with pytest.raises(InputError) as info:
        load_preset("wood", ["structure.block_size=0.05", "structure.blocks=[2, 2, 2]"])
    msg = str(info.value)
    assert "structure.block_size" in msg and "structure.blocks" in msg and "\n" not in msg
    # a block_size preset round-trips (blocks: null)
    p = load_preset("paper", ["structure.block_size=0.1"])
    back = load_text(tmp_path, preset_yaml(p), name="back.yaml")
    assert back == p and back.structure.blocks is None


def test_structure_and_particles_ranges(tmp_path):
    def err(text):
        return error_of(tmp_path, text)

    assert "structure.blocks[0]: expected an integer in [1, 64], got 0" in err("structure: {blocks: [0, 6, 6]}")
    assert "structure.blocks[2]: expected an integer in [1, 64], got 65" in err("structure: {blocks: [6, 6, 65]}")
    assert "structure.blocks[1]: expected an integer, got 6.5" in err("structure: {blocks: [6, 6.5, 6]}")
    assert "structure.blocks: expected a list of 3 integers [nx, ny, nz] in [1, 64], got 6" in err(
        "structure: {blocks: 6}"
    )
    assert "structure.block_size: expected a number in (0, 1e6], got 0" in err("structure: {block_size: 0}")
    assert "structure.propagation: expected a number in [0, 1], got 1.5" in err("structure: {propagation: 1.5}")
    assert "structure.rotation_scale: expected a number in (0, 1e6], got 0" in err("structure: {rotation_scale: 0}")
    assert "structure.enabled: expected true or false, got 1" in err("structure: {enabled: 1}")
    assert "structure.removal: expected true or false, got 'yes please'" in err("structure: {removal: yes please}")
    assert "structure.rotation: expected 'weighted' or 'random', got 'spin'" in err("structure: {rotation: spin}")
    assert "structure.skinning: expected 'trilinear' or 'rigid'" in err("structure: {skinning: smooth}")
    assert "structure.topology: expected 'constant' or 'varying'" in err("structure: {topology: welded}")
    assert "structure.guide_color[2]: expected a number in [0, 1], got 2" in err("structure: {guide_color: [0, 0, 2]}")
    assert "particles.wind: expected a list of 3 numbers [x, y, z], got [1, 2]" in err("particles: {wind: [1, 2]}")
    assert "particles.fire.count: expected an integer in [0, 1000000], got -1" in err("particles: {fire: {count: -1}}")
    assert "particles.smoke.count: expected an integer in [0, 1000000], got 1000001" in err(
        "particles: {smoke: {count: 1000001}}"
    )
    assert "particles.smoke.opacity: expected a number in [0, 1], got 2" in err("particles: {smoke: {opacity: 2}}")
    assert "particles.fire.lifetime: expected a number in (0, 10000], got 0" in err("particles: {fire: {lifetime: 0}}")
    assert "particles.fire.lifetime_jitter: expected a number in [0, 1]" in err("particles: {fire: {lifetime_jitter: 1.1}}")
    assert "particles.fire.smoke_handoff: expected a number in [0, 1]" in err("particles: {fire: {smoke_handoff: -0.1}}")
    assert "particles.smoke.drag: expected a number in [0, 1e6], got -1" in err("particles: {smoke: {drag: -1}}")
    assert "particles.smoke.smolder_rate: expected a number in [0, 1e6]" in err("particles: {smoke: {smolder_rate: -1}}")
    with pytest.raises(InputError) as info:
        load_preset("wood", ["structure.propagation=1.5"])
    assert str(info.value) == "--set structure.propagation: expected a number in [0, 1], got 1.5"


def test_structure_and_particles_unknown_keys(tmp_path):
    assert "structure.blok_size: unknown key (did you mean 'block_size'?)" in error_of(
        tmp_path, "structure: {blok_size: 0.1}"
    )
    assert "did you mean 'structure'?" in error_of(tmp_path, "structur: {}")
    assert "particles.smoke.opactiy: unknown key (did you mean 'opacity'?)" in error_of(
        tmp_path, "particles: {smoke: {opactiy: 0.5}}"
    )
    # the pool-specific keys belong to their own pool only
    msg = error_of(tmp_path, "particles: {fire: {opacity: 0.5}}")
    assert "particles.fire.opacity: unknown key" in msg and "smoke_handoff" in msg
    msg = error_of(tmp_path, "particles: {smoke: {smoke_handoff: 0.5}}")
    assert "particles.smoke.smoke_handoff: unknown key" in msg and "smolder_rate" in msg
    assert "particles.zzz: unknown key" in error_of(tmp_path, "particles: {zzz: 1}")


def test_block_size_cap_warning(tmp_path):
    # relative: cells along an axis <= D / (block_size·D), so no mesh is needed
    assert preset_warnings(load_text(tmp_path, "structure: {block_size: 0.02}")) == []
    warnings = preset_warnings(load_text(tmp_path, "structure: {block_size: 0.01}"))
    assert len(warnings) == 1 and "\n" not in warnings[0]
    assert "structure.block_size" in warnings[0] and "capped at 64" in warnings[0]
    # structure off: nothing is cut, nothing to warn about
    assert preset_warnings(load_text(tmp_path, "structure: {enabled: false, block_size: 0.01}")) == []
    # absolute: judged against a mesh (D = √18 ≈ 4.24)
    absolute = load_text(tmp_path, "units: absolute\nheat: {heat_index: 1}\nstructure: {block_size: 0.05}")
    assert preset_warnings(absolute) == []
    warnings = preset_warnings(absolute, make_mesh())
    assert len(warnings) == 1 and "structure.block_size" in warnings[0] and "capped at 64" in warnings[0]
    absolute = load_text(tmp_path, "units: absolute\nheat: {heat_index: 1}\nstructure: {block_size: 0.1}")
    assert preset_warnings(absolute, make_mesh()) == []


def test_builtin_structure_and_particles_character():
    wood, paper, plastic = load_preset("wood"), load_preset("paper"), load_preset("plastic")
    metal, charcoal = load_preset("metal"), load_preset("charcoal")
    assert paper.structure.rotation_scale > wood.structure.rotation_scale
    assert paper.structure.blocks == (8, 8, 8) and paper.structure.propagation == 0.5
    assert paper.particles.fire.lifetime < wood.particles.fire.lifetime
    assert paper.particles.fire.buoyancy > wood.particles.fire.buoyancy
    assert paper.particles.smoke.count < wood.particles.smoke.count
    assert plastic.structure.rotation == "weighted" and plastic.structure.propagation == 0.4
    assert plastic.particles.smoke.count > wood.particles.smoke.count
    assert plastic.particles.smoke.opacity > wood.particles.smoke.opacity
    assert metal.structure.rotation_scale == 0.02 and metal.structure.removal is False
    assert metal.particles.fire.count < wood.particles.fire.count
    assert charcoal.structure.rotation == "random"
    assert charcoal.structure.rotation_scale < wood.structure.rotation_scale
    assert charcoal.particles.fire.count == 600 and charcoal.particles.smoke.count == 2400
    assert charcoal.particles.smoke.lifetime > wood.particles.smoke.lifetime
    assert charcoal.particles.smoke.smolder_rate > wood.particles.smoke.smolder_rate


def test_builtin_yaml_keeps_lists_inline():
    for name in BUILTINS:
        text = preset_yaml(load_preset(name))
        assert "\n  blocks: [" in text and "\n  guide_color: [" in text and "\n  wind: [" in text
        assert "\nstructure:\n" in text and "\nparticles:\n" in text and "\n  fire:\n" in text


# ------------------------------------------------------------------------------ hash


def test_hash_stable_and_sensitive(tmp_path):
    a = load_preset("wood")
    assert a.hash() == load_preset("wood").hash()
    assert len(a.hash()) == 64 and int(a.hash(), 16) >= 0
    canonical = json.dumps(a.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    assert a.hash() == hashlib.sha256(canonical.encode()).hexdigest()
    b = load_preset("wood", ["deform.density=0.51"])
    assert b.hash() != a.hash() and b != a
    # key order in the file does not matter, only resolved values
    x = load_text(tmp_path, "name: n\nheat: {spread_speed: 0.2, heat_index: 30}\n")
    y = load_text(tmp_path, "heat: {heat_index: 30, spread_speed: 0.2}\nname: n\n", name="other.yaml")
    assert x.hash() == y.hash() and x == y


# ------------------------------------------------------------------------------ messages


def test_unknown_key_did_you_mean(tmp_path):
    msg = error_of(tmp_path, "heat:\n  spred_speed: 0.2\n", name="wood.yaml")
    assert msg == "wood.yaml: heat.spred_speed: unknown key (did you mean 'spread_speed'?)"
    assert "did you mean 'heat'?" in error_of(tmp_path, "hea: {}\n")


def test_unknown_key_lists_allowed(tmp_path):
    msg = error_of(tmp_path, "deform:\n  zzzz: 1\n")
    assert "deform.zzzz: unknown key" in msg and "meltability" in msg and "displacement_scale" in msg


def test_out_of_range_names_key_value_range(tmp_path):
    msg = error_of(tmp_path, "deform:\n  density: 1.5\n")
    assert msg == "mine.yaml: deform.density: expected a number in (0, 1), got 1.5"
    assert "substeps: expected an integer in [1, 64], got 0" in error_of(tmp_path, "substeps: 0")
    assert "heat.spread_speed: expected a number in (0, 1e6], got -1" in error_of(tmp_path, "heat: {spread_speed: -1}")
    assert "look.base_color[1]: expected a number in [0, 1], got 2" in error_of(
        tmp_path, "look: {base_color: [1, 2, 0]}"
    )
    msg = error_of(tmp_path, "regions:\n  - {box: {min: [0,0,0], max: [1,1,1]}, set: {density: 2}}\n")
    assert "regions[0].set.density: expected a number in (0, 1), got 2" in msg
    assert "finite" in error_of(tmp_path, "deform: {density: .nan}")


def test_wrong_type_names_type(tmp_path):
    assert "deform.density: expected a number, got 'fast'" in error_of(tmp_path, "deform: {density: fast}")
    assert "substeps: expected an integer, got 2.5" in error_of(tmp_path, "substeps: 2.5")
    assert "deform.density: expected a number, got true" in error_of(tmp_path, "deform: {density: true}")
    assert "heat: expected a mapping" in error_of(tmp_path, "heat: 5")
    assert "units: expected 'relative' or 'absolute', got 'rel'" in error_of(tmp_path, "units: rel")
    assert "list of 3 numbers" in error_of(tmp_path, "heat: {sources: [[1, 2]]}")
    assert "name: expected a string" in error_of(tmp_path, "name: 12")


def test_exclusive_pairs(tmp_path):
    msg = error_of(tmp_path, "burn:\n  burn_time: 2\n  flammability: 40\n")
    assert "burn:" in msg and "burn_time" in msg and "flammability" in msg
    msg = error_of(tmp_path, "heat: {spread_speed: 0.2, delta_r: 0.01}")
    assert "spread_speed" in msg and "delta_r" in msg
    p = load_text(tmp_path, "burn: {flammability: 40}")
    assert p.burn.flammability == 40 and p.burn.burn_time is None
    p = load_text(tmp_path, "heat: {delta_r: 0.01}")
    assert p.heat.delta_r == 0.01 and p.heat.spread_speed is None
    assert "null for both" in error_of(tmp_path, "burn: {burn_time: null}")
    msg = error_of(tmp_path, "regions:\n  - {material: W*, set: {burn_time: 1, flammability: 2}}\n")
    assert "regions[0].set" in msg and "burn_time" in msg and "flammability" in msg


def test_region_shape_errors(tmp_path):
    two = "regions:\n  - {box: {min: [0,0,0], max: [1,1,1]}, sphere: {center: [0,0,0], radius: 1}, set: {density: 0.2}}"
    assert "regions[0]: expected exactly one selector" in error_of(tmp_path, two)
    assert "regions[0].set: expected this key" in error_of(tmp_path, "regions:\n  - {material: W}")
    assert "at least one of" in error_of(tmp_path, "regions:\n  - {material: W, set: {}}")
    assert "min <= max" in error_of(tmp_path, "regions:\n  - {box: {min: [0,0,0], max: [1,1,-1]}, set: {density: 0.2}}")
    assert "regions[0].box.mn: unknown key (did you mean 'min'?)" in error_of(
        tmp_path, "regions:\n  - {box: {mn: [0,0,0], max: [1,1,1]}, set: {density: 0.2}}"
    )
    assert "regions[0].vertex_color.channel: expected 'r', 'g', 'b' or 'a'" in error_of(
        tmp_path, "regions:\n  - {vertex_color: {channel: x}, set: {density: 0.2}}"
    )


def test_unknown_builtin_lists_names(tmp_path):
    with pytest.raises(InputError) as info:
        load_preset("woods")
    msg = str(info.value)
    assert msg.startswith("woods: ") and "did you mean 'wood'" in msg
    assert all(n in msg for n in BUILTINS)
    with pytest.raises(InputError, match="no such file"):
        load_preset(str(tmp_path / "absent.yaml"))
    with pytest.raises(InputError, match="folder"):
        load_preset(str(tmp_path))
    with pytest.raises(InputError, match=r"\.yaml/\.yml"):
        load_preset(write(tmp_path, "{}", name="preset.txt"))


# ------------------------------------------------------------------------------ --set


def test_override_number_nested_list():
    p = load_preset("wood", ["heat.spread_speed=0.2", "deform.density=0.7", "heat.sources=[[0.5, 0, 0.5]]",
                             "name=custom", "substeps=4"])
    assert p.heat.spread_speed == 0.2 and p.deform.density == 0.7
    assert p.heat.sources == ((0.5, 0.0, 0.5),)
    assert p.name == "custom" and p.substeps == 4
    # later overrides win
    assert load_preset("wood", ["heat.spread_speed=0.2", "heat.spread_speed=0.3"]).heat.spread_speed == 0.3


def test_override_regions_and_index():
    regions = "regions=[{material: 'Metal*', set: {flammability: 0}}]"
    p = load_preset("wood", [regions, "regions[0].set.density=0.2"])
    assert p.regions[0].material == "Metal*" and p.regions[0].set.density == 0.2
    assert load_preset("wood", [regions, "regions=[]"]).regions == ()
    with pytest.raises(InputError) as info:
        load_preset("wood", ["regions[0].set.density=0.2"])
    assert str(info.value).startswith("--set regions[0].set.density: ")


def test_override_pair_clears_the_files_choice():
    p = load_preset("wood", ["burn.flammability=40"])
    assert p.burn.flammability == 40 and p.burn.burn_time is None
    p = load_preset("wood", ["heat.delta_r=0.02"])
    assert p.heat.delta_r == 0.02 and p.heat.spread_speed is None
    with pytest.raises(InputError) as info:
        load_preset("wood", ["burn.flammability=40", "burn.burn_time=2"])
    assert "burn.flammability" in str(info.value) and "burn.burn_time" in str(info.value)


def test_override_errors_name_the_set():
    def err(*items):
        with pytest.raises(InputError) as info:
            load_preset("wood", list(items))
        msg = str(info.value)
        assert "\n" not in msg
        return msg

    assert err("heat.spread_speed=-1") == "--set heat.spread_speed: expected a number in (0, 1e6], got -1.0"
    assert err("heat.spred_speed=1") == "--set heat.spred_speed: unknown key (did you mean 'spread_speed'?)"
    assert err("heat.spread_speed").startswith("--set: expected key.path=value")
    assert err("=3").startswith("--set: ")
    assert err("heat..x=1").startswith("--set: ")
    assert err("heat.spread_speed=[1").startswith("--set heat.spread_speed: YAML syntax error")
    assert err("regions=[{material: W, set: {density: 3}}]") == (
        "--set regions: regions[0].set.density: expected a number in (0, 1), got 3.0"
    )
    assert err("heat.spread_speed.x=1").startswith("--set heat.spread_speed.x: expected heat.spread_speed to be a mapping")


# ------------------------------------------------------------------------------ safety


def test_oversize_file_refused_before_reading(tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:
        f.truncate(64 << 20)  # sparse: instant to make, slow to read
    t = time.perf_counter()
    with pytest.raises(InputError) as info:
        load_preset(path)
    assert time.perf_counter() - t < 0.5
    assert "expected a preset of at most 1 MiB" in str(info.value) and "huge.yaml" in str(info.value)
    just_over = write(tmp_path, "#" * config.MAX_PRESET_BYTES + "\n", name="over.yaml")
    with pytest.raises(InputError, match="at most 1 MiB"):
        load_preset(just_over)


def test_size_limit_is_read_from_config(tmp_path, monkeypatch):
    monkeypatch.setattr(config, "MAX_PRESET_BYTES", 16)
    with pytest.raises(InputError, match="at most 16 bytes"):
        load_text(tmp_path, "description: more than sixteen bytes\n")


BILLION_LAUGHS = """\
a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
"""


def test_billion_laughs_refused_fast(tmp_path):
    t = time.perf_counter()
    msg = error_of(tmp_path, BILLION_LAUGHS)
    assert time.perf_counter() - t < 0.5
    assert "alias" in msg


def test_fewer_aliases_that_still_explode_refused(tmp_path):
    # 5 levels of 10: under the alias count, but 10^5 values once expanded
    text = "a: &a [1,1,1,1,1,1,1,1,1,1]\n" + "".join(
        f"{n}: &{n} [{', '.join([f'*{p}'] * 10)}]\n" for p, n in zip("abcd", "bcde")
    )
    t = time.perf_counter()
    assert "expected at most" in error_of(tmp_path, text)
    assert time.perf_counter() - t < 0.5
    assert "recursive" in error_of(tmp_path, "a: &a [*a]\n")
    assert "deep" in error_of(tmp_path, "a: " + "[" * 200 + "]" * 200 + "\n")


def test_a_few_aliases_are_fine(tmp_path):
    text = "look:\n  base_color: &c [0.5, 0.5, 0.5]\n  char_color: *c\n"
    assert load_text(tmp_path, text).look.char_color == (0.5, 0.5, 0.5)
    # an override into shared (aliased) YAML edits only the key it names
    text = "regions:\n  - {material: W, set: &s {density: 0.2}}\n  - {material: M, set: *s}\n"
    p = load_text(tmp_path, text, ["regions[0].set.density=0.9"])
    assert p.regions[0].set.density == 0.9 and p.regions[1].set.density == 0.2


def test_yaml_syntax_error_one_line(tmp_path):
    msg = error_of(tmp_path, "heat:\n  spread_speed: [1\n")
    assert "YAML syntax error at line" in msg and "column" in msg
    assert "duplicate key 'a'" in error_of(tmp_path, "heat: {}\nburn: {}\nheat: {}\n".replace("heat", "a"))
    assert "text key" in error_of(tmp_path, "1: 2\n")
    assert "YAML error" in error_of(tmp_path, "!!python/object:os.system {}\n")
    assert "YAML error" in error_of(tmp_path, "a: \x01\n")


def test_top_level_must_be_mapping(tmp_path):
    assert "expected a mapping of preset keys at the top level, got a list" in error_of(tmp_path, "- a\n- b\n")
    assert "top level" in error_of(tmp_path, "just words\n")


def test_undecodable_file(tmp_path):
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(InputError, match="UTF-8"):
        load_preset(path)


# ------------------------------------------------------------------------------ heat_index vs A


def test_heat_index_warning_and_refusal(tmp_path):
    p = load_text(tmp_path, "heat: {heat_index: 5}")
    warnings = preset_warnings(p)
    assert len(warnings) == 1 and "heat.heat_index" in warnings[0] and "\n" not in warnings[0]
    assert preset_warnings(load_text(tmp_path, "heat: {heat_index: 8}")) == []
    msg = error_of(tmp_path, "heat: {heat_index: 1.5}")
    assert "heat.heat_index" in msg and "would not follow distance at all" in msg
    # no noise, no constraint; absolute units are judged against a mesh
    assert preset_warnings(load_text(tmp_path, "heat: {heat_index: 1, irregularity: {amplitude: 0}}")) == []
    absolute = load_text(tmp_path, "units: absolute\nheat: {heat_index: 1}")
    assert preset_warnings(absolute) == []
    mesh = make_mesh()  # D² = 18: ψ_rel = 18, over 8A
    assert preset_warnings(absolute, mesh) == []
    assert "heat.heat_index" in preset_warnings(load_text(tmp_path, "units: absolute\nheat: {heat_index: 0.2}"), mesh)[0]
    with pytest.raises(InputError, match="--set heat.heat_index"):
        load_preset("wood", ["heat.heat_index=1"])


# ------------------------------------------------------------------------------ regions → vertices


def test_no_regions_gives_preset_values():
    mesh = make_mesh()
    preset = load_preset("wood")
    vp = resolve_vertex_params(preset, mesh, dt=1 / 48)
    assert isinstance(vp, VertexParams)
    assert vp.flammability.dtype == np.int32 and vp.flammability.shape == (6,)
    assert (vp.flammability == 96).all()  # wood's 2 s at 48 steps per second
    for arr in (vp.meltability, vp.displacement_scale, vp.density, vp.bond_strength, vp.rotation_scale):
        assert arr.dtype == np.float32 and arr.shape == (6,)
    assert np.allclose(vp.rotation_scale, preset.structure.rotation_scale)
    assert np.allclose(vp.meltability, preset.deform.meltability)
    assert vp.region_of_vertex.dtype == np.int16 and (vp.region_of_vertex == -1).all()
    assert (resolve_vertex_params(load_preset("metal"), mesh, 1 / 48).flammability == 0).all()


def regions_preset(tmp_path, body: str, head: str = "") -> Preset:
    return load_text(tmp_path, head + "regions:\n" + body)


def selected(vp: VertexParams, i: int) -> list[int]:
    return np.flatnonzero(vp.region_of_vertex == i).tolist()


def test_region_box_relative_and_absolute(tmp_path):
    mesh = make_mesh()
    p = regions_preset(tmp_path, "  - {box: {min: [0, 0, 0], max: [0.3, 1, 1]}, set: {density: 0.2}}\n")
    vp = resolve_vertex_params(p, mesh, 0.02)
    assert selected(vp, 0) == [0, 1, 2]
    assert np.allclose(vp.density, [0.2, 0.2, 0.2, 0.5, 0.5, 0.5])
    # the whole box (fractions 0..1) holds every vertex, extremes included
    p = regions_preset(tmp_path, "  - {box: {min: [0, 0, 0], max: [1, 1, 1]}, set: {density: 0.2}}\n")
    assert selected(resolve_vertex_params(p, mesh, 0.02), 0) == [0, 1, 2, 3, 4, 5]
    p = regions_preset(
        tmp_path, "  - {box: {min: [2.5, -1, -1], max: [4, 0.5, 0.5]}, set: {density: 0.2}}\n", "units: absolute\n"
    )
    assert selected(resolve_vertex_params(p, mesh, 0.02), 0) == [3, 4]


def test_region_sphere(tmp_path):
    mesh = make_mesh()  # D = √18 ≈ 4.24; radius 0.3 D ≈ 1.27 around (4, 0, 0)
    p = regions_preset(tmp_path, "  - {sphere: {center: [1, 0, 0], radius: 0.3}, set: {bond_strength: 0.9}}\n")
    vp = resolve_vertex_params(p, mesh, 0.02)
    assert selected(vp, 0) == [3, 4]
    assert np.allclose(vp.bond_strength[[3, 4]], 0.9) and np.allclose(vp.bond_strength[[0, 1, 2, 5]], 0.5)


def test_region_material_fnmatch(tmp_path):
    mesh = make_mesh()
    p = regions_preset(tmp_path, "  - {material: 'Metal*', set: {flammability: 0, meltability: 0.01}}\n")
    vp = resolve_vertex_params(p, mesh, 0.02)
    assert selected(vp, 0) == [1, 2, 3, 4, 5]  # any incident face in Metal_Screw or Metal_Bolt
    assert vp.flammability.tolist() == [150, 0, 0, 0, 0, 0]
    assert np.allclose(vp.meltability[1:], 0.01)
    p = regions_preset(tmp_path, "  - {material: 'Metal_Sc?ew', set: {density: 0.3}}\n")
    assert selected(resolve_vertex_params(p, mesh, 0.02), 0) == [3, 4, 5]


def test_region_material_must_match(tmp_path):
    p = regions_preset(tmp_path, "  - {material: 'Steel*', set: {flammability: 0}}\n")
    with pytest.raises(InputError) as info:
        resolve_vertex_params(p, make_mesh(), 0.02)
    msg = str(info.value)
    assert msg.startswith("mine.yaml: regions[0].material: ") and "\n" not in msg
    assert "'Steel*'" in msg and "'Wood'" in msg and "'Metal_Screw'" in msg and "'Metal_Bolt'" in msg


def test_region_material_matches_group_aliases(tmp_path):
    # RestMesh.group_aliases: a group answers to its material and node names too
    mesh = make_mesh()
    mesh.group_aliases = (("Wood", "oak", "0"), ("Metal_Screw", "steel", "1"), ("Metal_Bolt", "steel", "2"))
    p = regions_preset(tmp_path, "  - {material: steel, set: {flammability: 0}}\n")
    assert selected(resolve_vertex_params(p, mesh, 0.02), 0) == [1, 2, 3, 4, 5]
    p = regions_preset(tmp_path, "  - {material: 'o*k', set: {flammability: 0}}\n")
    assert selected(resolve_vertex_params(p, mesh, 0.02), 0) == [0, 1, 2]
    p = regions_preset(tmp_path, "  - {material: iron, set: {flammability: 0}}\n")
    with pytest.raises(InputError) as info:
        resolve_vertex_params(p, mesh, 0.02)
    assert "'oak', 'Metal_Screw', 'steel', 'Metal_Bolt')" in str(info.value)


def test_region_vertex_color(tmp_path):
    p = regions_preset(tmp_path, "  - {vertex_color: {channel: r, min: 0.5}, set: {displacement_scale: 0.1}}\n")
    vp = resolve_vertex_params(p, make_mesh(), 0.02)
    assert selected(vp, 0) == [3, 4, 5]  # r = 0, .2, .4, .6, .8, 1
    assert np.allclose(vp.displacement_scale, [0.3, 0.3, 0.3, 0.1, 0.1, 0.1])
    p = regions_preset(tmp_path, "  - {vertex_color: {channel: g, min: 0.1, max: 0.5}, set: {density: 0.1}}\n")
    assert selected(resolve_vertex_params(p, make_mesh(), 0.02), 0) == [3, 4]
    with pytest.raises(InputError) as info:
        resolve_vertex_params(p, make_mesh(colors=False), 0.02)
    msg = str(info.value)
    assert msg.startswith("mine.yaml: regions[0].vertex_color: ") and "vertex colours" in msg


def test_later_region_wins(tmp_path):
    body = (
        "  - {box: {min: [0, 0, 0], max: [1, 1, 1]}, set: {density: 0.2, meltability: 0.05}}\n"
        "  - {sphere: {center: [1, 0, 0], radius: 0.3}, set: {density: 0.7}}\n"
    )
    vp = resolve_vertex_params(regions_preset(tmp_path, body), make_mesh(), 0.02)
    assert vp.region_of_vertex.tolist() == [0, 0, 0, 1, 1, 0]
    assert np.allclose(vp.density, [0.2, 0.2, 0.2, 0.7, 0.7, 0.2])
    assert np.allclose(vp.meltability, 0.05)  # the later region left ε alone


def test_region_rotation_scale(tmp_path):
    body = (
        "  - {box: {min: [0, 0, 0], max: [0.3, 1, 1]}, set: {rotation_scale: 0.9}}\n"
        "  - {material: Metal_Screw, set: {rotation_scale: 0.05, density: 0.9}}\n"
    )
    p = regions_preset(tmp_path, body, "structure: {rotation_scale: 0.4}\n")
    assert p.regions[0].set.rotation_scale == 0.9 and p.regions[1].set.density == 0.9
    vp = resolve_vertex_params(p, make_mesh(), 0.02)
    assert vp.rotation_scale.dtype == np.float32
    assert np.allclose(vp.rotation_scale, [0.9, 0.9, 0.9, 0.05, 0.05, 0.05])
    assert np.allclose(vp.density, [0.5, 0.5, 0.5, 0.9, 0.9, 0.9])  # the first region left ρ alone
    # γ alone is a valid set; out of range is refused with the key
    assert load_text(tmp_path, "regions:\n  - {material: W, set: {rotation_scale: 2}}").regions[0].set.rotation_scale == 2
    msg = error_of(tmp_path, "regions:\n  - {material: W, set: {rotation_scale: 0}}")
    assert "regions[0].set.rotation_scale: expected a number in (0, 1e6], got 0" in msg
    assert "rotation_scale" in error_of(tmp_path, "regions:\n  - {material: W, set: {}}")
    back = load_text(tmp_path, preset_yaml(p), name="back.yaml")
    assert back == p


def test_burn_time_to_steps(tmp_path):
    body = (
        "  - {box: {min: [0, 0, 0], max: [0.3, 1, 1]}, set: {burn_time: 0.5}}\n"
        "  - {material: Metal_Screw, set: {flammability: 7}}\n"
        "  - {vertex_color: {channel: r, min: 0.2, max: 0.2}, set: {burn_time: 0.001}}\n"
    )
    p = regions_preset(tmp_path, body, "burn: {burn_time: 2.0}\n")
    vp = resolve_vertex_params(p, make_mesh(), dt=1 / 48)
    # base 2 s → 96 steps; 0.5 s → 24; a tiny burn_time never rounds to INERT
    assert vp.flammability.tolist() == [24, 1, 24, 7, 7, 7]
    assert resolve_vertex_params(p, make_mesh(), dt=1 / 24).flammability.tolist() == [12, 1, 12, 7, 7, 7]
    assert (resolve_vertex_params(load_text(tmp_path, "burn: {flammability: 33}"), make_mesh(), 0.5)
            .flammability == 33).all()
    assert (resolve_vertex_params(load_text(tmp_path, "name: defaults"), make_mesh(), 1 / 10).flammability == 30).all()


def test_resolve_point_and_length():
    mesh = make_mesh()
    rel, absolute = load_preset("wood"), load_preset("wood", ["units=absolute"])
    assert np.allclose(resolve_point(rel, mesh, [0.5, 0.5, 0.5]), [2.0, 0.5, 0.5])
    assert np.allclose(resolve_point(rel, mesh, [1, 0, 1]), [4.0, 0.0, 1.0])
    assert np.allclose(resolve_point(absolute, mesh, [0.5, 0.5, 0.5]), [0.5, 0.5, 0.5])
    assert resolve_point(rel, mesh, (0, 0, 0)).dtype == np.float64
    assert resolve_length(rel, mesh, 0.5) == pytest.approx(0.5 * np.sqrt(18))
    assert resolve_length(absolute, mesh, 0.5) == 0.5


# ------------------------------------------------------------------------------ extends, search path

README = Path(__file__).resolve().parents[1] / "README.md"


def changed_keys(a: dict, b: dict, prefix: str = "") -> set:
    """Dotted keys whose values differ between two model_dump()s (nested mappings walked)."""
    out = set()
    for key in a.keys() | b.keys():
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            out |= changed_keys(x, y, f"{prefix}{key}.")
        elif x != y:
            out.add(f"{prefix}{key}")
    return out


def readme_example() -> str:
    """The README's "wood with metal screws" preset block, as a user would copy it."""
    text = README.read_text()
    start = text.index("# my_chair.yaml")
    return text[start:text.index("```", start)]


def test_readme_example_is_wood_with_screws(tmp_path):
    example = readme_example()
    assert "extends: wood" in example
    chair = load_text(tmp_path, example, name="my_chair.yaml")
    wood = load_preset("wood")
    own = yaml.safe_load(example)
    own_keys = {f"{k}.{sk}" if isinstance(v, dict) else k
                for k, v in own.items() if k != "extends" for sk in (v if isinstance(v, dict) else [k])}
    assert changed_keys(chair.model_dump(), wood.model_dump()) == own_keys
    assert chair.regions[0].set.burn_time == 0 and chair.name == "my_chair"


def test_extends_chain_merges_mappings_and_replaces_lists(tmp_path):
    write(tmp_path, "description: base\nheat: {spread_speed: 0.3, sources: [[0, 0, 0]]}\n"
          "burn: {burn_time: 5.0}\n", "base.yaml")
    write(tmp_path, "extends: base.yaml\nheat: {metric: surface}\nlook: {roughness: 0.2}\n",
          "mid.yaml")
    child = load_text(tmp_path, "extends: ./mid.yaml\nheat: {sources: [[1, 1, 1]]}\n"
                      "burn: {flammability: 7}\n", name="child.yaml")
    assert child.name == "child"  # never inherited
    assert child.description == "base"
    assert (child.heat.spread_speed, child.heat.metric) == (0.3, "surface")  # merged key by key
    assert child.heat.sources == ((1.0, 1.0, 1.0),)  # a list is replaced whole
    assert (child.burn.flammability, child.burn.burn_time) == (7, None)  # the pair's other half goes
    assert child.look.roughness == 0.2
    default = Preset()
    assert child.deform == default.deform  # what no layer sets is the schema's default


def test_extends_paths_are_relative_to_the_file(tmp_path):
    (tmp_path / "lib").mkdir()
    write(tmp_path, "burn: {burn_time: 9.0}\n", "lib/base.yaml")
    write(tmp_path, "extends: base.yaml\n", "lib/leaf.yaml")
    (tmp_path / "elsewhere").mkdir()
    os.chdir(tmp_path / "elsewhere")  # the autouse fixture's monkeypatch restores the cwd
    assert load_preset(tmp_path / "lib" / "leaf.yaml").burn.burn_time == 9.0


@pytest.mark.parametrize("files,message", [
    ({"a.yaml": "extends: b.yaml\n", "b.yaml": "extends: ./a.yaml\n"},
     "a.yaml: extends: expected a chain without cycles, got a.yaml -> b.yaml -> a.yaml"),
    ({"a.yaml": "extends: a.yaml\n"}, "expected a chain without cycles, got a.yaml -> a.yaml"),
    ({"a.yaml": "extends: 3\n"}, "a.yaml: extends: expected a preset name or a path"),
    ({"a.yaml": "extends: ''\n"}, "a.yaml: extends: expected a preset name or a path"),
    ({"a.yaml": "extends: woood\n"}, "woood: unknown preset (did you mean 'wood'?)"),
    ({"a.yaml": "extends: gone.yaml\n"}, "expected an existing preset file"),
])
def test_extends_refused_in_one_line(tmp_path, files, message):
    for name, text in files.items():
        write(tmp_path, text, name)
    with pytest.raises(InputError) as info:
        load_preset("a.yaml")
    assert message in str(info.value) and "\n" not in str(info.value)
    assert info.value.exit_code == 2


def test_extends_error_names_the_file_that_set_the_key(tmp_path):
    write(tmp_path, "deform: {density: 1.5}\n", "parent.yaml")
    with pytest.raises(InputError) as info:
        load_text(tmp_path, "extends: parent.yaml\nburn: {burn_time: 1.0}\n", name="kid.yaml")
    assert str(info.value).startswith("parent.yaml: deform.density: expected a number in (0, 1)")
    msg = error_of(tmp_path, "extends: parent.yaml\ndeform: {density: 2.0}\n", name="kid.yaml")
    assert msg.startswith("kid.yaml: deform.density")  # the child's own value is the bad one


def test_preset_path_searched_before_builtins(tmp_path, monkeypatch):
    studio, shared = tmp_path / "studio", tmp_path / "shared"
    studio.mkdir(), shared.mkdir()
    # a show's wood on a studio's wood on the built-in wood: `extends: wood` in a wood.yaml
    # reaches the next wood down the search order, never itself
    (studio / "wood.yaml").write_text("extends: wood\ndescription: show wood\n"
                                      "heat: {spread_speed: 0.05}\n")
    (shared / "wood.yaml").write_text("extends: wood\nlook: {roughness: 0.3}\n")
    (shared / "chair.yml").write_text("extends: wood\nburn: {burn_time: 6.0}\n")
    monkeypatch.setenv("BURNBAKE_PRESET_PATH", f"{studio}{os.pathsep}{shared}")
    wood = load_preset("wood")
    builtin = load_preset(str(README.parent / "presets" / "wood.yaml"))
    assert wood.description == "show wood" and wood.heat.spread_speed == 0.05
    assert changed_keys(wood.model_dump(), builtin.model_dump()) == {
        "description", "heat.spread_speed", "look.roughness"}
    chair = load_preset("chair")  # in the second folder; its wood is the first folder's
    assert (chair.burn.burn_time, chair.heat.spread_speed, chair.name) == (6.0, 0.05, "chair")

    from burnbake.inputs.preset.loading import preset_catalog

    rows = [(e["name"], e["source"], e["hidden_by"]) for e in preset_catalog()]
    assert rows[:3] == [("wood", str(studio / "wood.yaml"), None),
                        ("chair", str(shared / "chair.yml"), None),
                        ("wood", str(shared / "wood.yaml"), str(studio / "wood.yaml"))]
    assert ("wood", "built-in", str(studio / "wood.yaml")) in rows
    assert [r[0] for r in rows[3:]] == BUILTINS


def test_preset_catalog_survives_a_broken_file(tmp_path, monkeypatch):
    (tmp_path / "bad.yaml").write_text("heat: {spread_speed: -1}\n")
    monkeypatch.setenv("BURNBAKE_PRESET_PATH", str(tmp_path))
    from burnbake.inputs.preset.loading import preset_catalog

    bad = preset_catalog()[0]
    assert bad["name"] == "bad" and bad["description"].startswith("error: ")
    assert "heat.spread_speed" in bad["description"]
