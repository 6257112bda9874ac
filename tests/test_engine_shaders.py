"""The engine decoders of shaders/ compile: WebGL 2's GLSL ES 3.00 and the HLSL of Unity's
Custom Function include and Unreal's Custom expressions, through glslangValidator (each HLSL
file inside a small entry point that calls it, as the engine would). Godot's shading language
has no offline compiler: its shaders are checked for what the include must provide, and each
stage, its Godot-only lines and built-ins translated, compiles as GLSL ES 3.00."""

import pathlib
import re
import shutil
import subprocess

import pytest

from burnbake.outputs.vat.shaders import ALL, GODOT, INCLUDE_LINE, shader_files, write_shaders

GLSLANG = shutil.which("glslangValidator")
needs_glslang = pytest.mark.skipif(
    GLSLANG is None, reason="glslangValidator is absent (Debian: apt-get install glslang-tools)")

# Unity: the include in both texture modes. Shader Graph passes UnityTexture2D (a struct of
# the texture and its sampler, from the render pipeline's Texture.hlsl); the stand-in below
# has the two members the include uses.
UNITY_GRAPH_PRELUDE = "struct UnityTexture2D { Texture2D tex; SamplerState samplerstate; };\n"
UNITY_BARE_PRELUDE = "#define BURNBAKE_VAT_BARE_TEXTURES\n"
UNITY_ENTRY = """
TEXTURES
float4 main(float2 uv1 : TEXCOORD1, float2 uv0 : TEXCOORD0, float t : TEXCOORD2) : SV_Position
{
    float frame;
    BurnbakeVATFrame_float(t, 24, 10, -1, 1, frame);
    float3 position, normal, albedo, emission;
    BurnbakeVAT_float(uv1, frame, 10, float3(-1, 0, -1), float3(1, 2, 1), 1, float3(-1, 1, 1),
                      P, N, A, E, position, normal, albedo, emission);
    float3 corner; float4 colour;
    BurnbakeVATSprite_float(uv1, uv0, frame, 10, float3(-1, 0, -1), float3(1, 2, 1), 0.1, 1,
                            float3(-1, 1, 1), float3(1, 0, 0), float3(0, 1, 0), P, A,
                            corner, colour);
    return float4(position + normal + albedo + emission + corner + colour.rgb, 1);
}
"""
UNITY_BARE_TEXTURES = "Texture2D P; Texture2D N; Texture2D A; Texture2D E;"
UNITY_GRAPH_TEXTURES = """Texture2D PT, NT, AT, ET; SamplerState S;
static UnityTexture2D P = { PT, S }; static UnityTexture2D N = { NT, S };
static UnityTexture2D A = { AT, S }; static UnityTexture2D E = { ET, S };"""
# Unreal: a Custom expression's body becomes the body of a function of its inputs, its extra
# outputs `out` parameters; each Texture Object input X comes with a sampler XSampler.
UNREAL_PRELUDE = "#define Texture2DSampleLevel(t, s, uv, lod) (t).SampleLevel((s), (uv), (lod))\n"


def unreal_wrapper(body: str, textures: list[str], inputs: str, outputs: str, call: str) -> str:
    decls = "".join(f"Texture2D {t}; SamplerState {t}Sampler;\n" for t in textures)
    return (UNREAL_PRELUDE + decls + f"float3 CustomExpression0({inputs}, {outputs})\n{{\n"
            + body + "\n}\n" + "float4 main(float2 uv1 : TEXCOORD1, float2 uv0 : TEXCOORD0, "
            "float3 local : POSITION) : SV_Position\n{\n" + call + "\n}\n")


UNREAL_MESH = dict(
    textures=["PositionTex", "NormalTex", "AlbedoTex", "EmissionTex"],
    inputs="float2 UV1, float Frame, float FrameCount, float3 BoundsMin, float3 BoundsMax, "
           "float EmissionScale, float SwapYZ, float UnitScale, float FlipV, float3 LocalPosition",
    outputs="out float3 Normal, out float3 Albedo, out float3 Emission",
    call="    float3 n, a, e;\n    float3 o = CustomExpression0(uv1, 3, 10, float3(-1, 0, -1), "
         "float3(1, 2, 1), 1, 1, 100, 0, local, n, a, e);\n    return float4(o + n + a + e, 1);")
UNREAL_SPRITE = dict(
    textures=["PositionTex", "ColorTex"],
    inputs="float2 UV1, float2 Corner, float Frame, float FrameCount, float SwapYZ, "
           "float UnitScale, float FlipV, float3 LocalPosition, float3 BoundsMin, "
           "float3 BoundsMax, float SizeMax, float ColorScale, float3 CameraRight, float3 CameraUp",
    outputs="out float4 Color",
    call="    float4 c;\n    float3 o = CustomExpression0(uv1, uv0, 3, 10, 1, 100, 0, local, "
         "float3(-1, 0, -1), float3(1, 2, 1), 0.1, 1, float3(1, 0, 0), float3(0, 1, 0), c);\n"
         "    return float4(o + c.rgb, c.a);")


def glslang(path: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([GLSLANG, *args, str(path)], capture_output=True, text=True,
                          timeout=120)


@pytest.fixture
def shaders(tmp_path) -> pathlib.Path:
    write_shaders(tmp_path)
    return tmp_path / "shaders"


def test_every_shader_is_written_self_contained(shaders):
    assert sorted(p.name for p in shaders.iterdir()) == sorted(ALL)
    for name, text in shader_files().items():
        assert INCLUDE_LINE not in text, name  # the GLSL decoder was inlined
    vert = (shaders / "burnbake_vat_mesh.vert").read_text()
    assert vert.startswith("#version 300 es") and "ivec2 bbvat_texel(" in vert


@needs_glslang
@pytest.mark.parametrize("name", ["burnbake_vat_mesh.vert", "burnbake_vat_mesh.frag",
                                  "burnbake_vat_sprite.vert", "burnbake_vat_sprite.frag"])
def test_webgl2_shaders_compile(shaders, name):
    result = glslang(shaders / name)
    assert result.returncode == 0, result.stdout + result.stderr


@needs_glslang
@pytest.mark.parametrize("prelude, textures", [(UNITY_BARE_PRELUDE, UNITY_BARE_TEXTURES),
                                               (UNITY_GRAPH_PRELUDE, UNITY_GRAPH_TEXTURES)],
                         ids=["bare-textures", "shader-graph-textures"])
def test_unity_custom_function_include_compiles(shaders, prelude, textures):
    wrapper = shaders / "unity_entry.hlsl"
    wrapper.write_text(prelude + (shaders / "BurnbakeVAT.hlsl").read_text()
                       + UNITY_ENTRY.replace("TEXTURES", textures))
    result = glslang(wrapper, "-D", "-V", "-e", "main", "-S", "vert", "-o", str(shaders / "u.spv"))
    assert result.returncode == 0, result.stdout + result.stderr


@needs_glslang
@pytest.mark.parametrize("name, spec", [("burnbake_vat_unreal.hlsl", UNREAL_MESH),
                                        ("burnbake_vat_unreal_sprite.hlsl", UNREAL_SPRITE)],
                         ids=["mesh", "sprite"])
def test_unreal_custom_expression_bodies_compile(shaders, name, spec):
    wrapper = shaders / "unreal_entry.hlsl"
    wrapper.write_text(unreal_wrapper((shaders / name).read_text(), **spec))
    result = glslang(wrapper, "-D", "-V", "-e", "main", "-S", "vert", "-o", str(shaders / "u.spv"))
    assert result.returncode == 0, result.stdout + result.stderr


@needs_glslang
def test_the_compile_check_can_fail(shaders):
    """A decoder with one wrong type is refused, in both languages: the checks above hold."""
    broken = shaders / "broken.vert"
    broken.write_text((shaders / "burnbake_vat_mesh.vert").read_text()
                      .replace("vec3 p = bbvat_position", "vec2 p = bbvat_position"))
    assert glslang(broken).returncode != 0
    wrapper = shaders / "broken.hlsl"
    wrapper.write_text(unreal_wrapper((shaders / "burnbake_vat_unreal.hlsl").read_text()
                                      .replace("Normal = n;", "Normal = n.xy;"), **UNREAL_MESH)
                       .replace("out float3 Normal", "out float3x3 Normal"))
    assert glslang(wrapper, "-D", "-V", "-e", "main", "-S", "vert", "-o",
                   str(shaders / "b.spv")).returncode != 0


def test_godot_shaders_use_only_what_their_include_defines(shaders):
    include = (shaders / "burnbake_vat.gdshaderinc").read_text()
    defined = set(re.findall(r"^\w+\s+(bbvat_\w+)\s*\(", include, re.M))
    assert {"bbvat_frame", "bbvat_texel", "bbvat_extent", "bbvat_oct_decode",
            "bbvat_billboard"} <= defined
    for name in GODOT[1:]:
        text = (shaders / name).read_text()
        assert text.startswith("//") and "\nshader_type spatial;" in text
        assert '#include "burnbake_vat.gdshaderinc"' in text
        assert set(re.findall(r"\b(bbvat_\w+)\s*\(", text)) <= defined, name
        # Godot names the carrier's TEXCOORD_1 UV2; the frame comes from TIME or `frame`
        assert "UV2" in text and "TIME" in text and "uniform int frame = -1;" in text


# Godot's shading language is GLSL ES 3.00 with its own header lines, uniform hints and
# initialisers, and built-ins; with those translated, each stage compiles as GLSL ES, so a
# wrong type, an undefined name or a bad call in a Godot shader fails here too.
GODOT_BUILTINS = {
    "vertex": "vec3 VERTEX; vec3 NORMAL; vec2 UV; vec2 UV2; float TIME; mat4 MODEL_MATRIX; "
              "mat4 INV_VIEW_MATRIX;",
    "fragment": "vec3 ALBEDO; vec3 EMISSION; float ROUGHNESS; float ALPHA; vec2 UV;",
}


def godot_stage_as_glsl(shaders: pathlib.Path, name: str, stage: str) -> str:
    text = (shaders / name).read_text()
    include = (shaders / "burnbake_vat.gdshaderinc").read_text()
    text = text.replace('#include "burnbake_vat.gdshaderinc"', include)
    text = re.sub(r"^(shader_type|render_mode)\b.*$", "", text, flags=re.M)
    text = re.sub(r"^(uniform\s+\w+\s+\w+)\s*(:[^;=]*)?(=[^;]*)?;", r"\1;", text, flags=re.M)
    text = re.sub(r"^varying\b", "out" if stage == "vertex" else "in", text, flags=re.M)
    other = "fragment" if stage == "vertex" else "vertex"
    text = re.sub(r"void %s\(\) \{.*?^\}" % other, "", text, flags=re.M | re.S)
    text = text.replace(f"void {stage}()", "void main()")
    header = ("#version 300 es\nprecision highp float;\nprecision highp int;\n"
              "precision highp sampler2D;\n" + GODOT_BUILTINS[stage] + "\n")
    return header + text


@needs_glslang
@pytest.mark.parametrize("name", GODOT[1:])
@pytest.mark.parametrize("stage", ["vertex", "fragment"])
def test_godot_shaders_compile_as_glsl_es(shaders, name, stage):
    path = shaders / f"godot_{pathlib.Path(name).stem}.{'vert' if stage == 'vertex' else 'frag'}"
    path.write_text(godot_stage_as_glsl(shaders, name, stage))
    result = glslang(path)
    assert result.returncode == 0, path.read_text() + result.stdout + result.stderr
