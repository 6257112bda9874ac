// burnbake-vat/1 decoder for Unity Shader Graph: Custom Function nodes (Type: File, Source: this
// file), in the vertex stage. The layout is NAME.json's "lookup": item i (vertex or particle
// slot) of frame f sits at column i % W, row f * R + i / W, row 0 the image's TOP row; the
// carrier's TEXCOORD_1 (Unity's UV1) picks the item's texel at frame 0.
//
// Unity puts v = 0 at the bottom of a texture, and glTFast flips glTF's v on import
// (v = 1 - v_top), so UV1 arrives bottom-origin and frame f is UV1.y - f / FrameCount. If your
// importer keeps glTF's v, pass float2(UV1.x, 1 - UV1.y). Import the textures with sRGB off,
// no mipmaps, no compression (RGBA Half for EXR, RGBA 64-bit for png16), filter Point, clamp.
//
// Axis: the decoded positions are in the cache's axes, as the .glb stores them; pass the same
// per-axis sign the importer applied to the carrier (glTFast mirrors x: (-1, 1, 1); UnityGLTF
// mirrors z: (1, 1, -1)). At frame 0 the decoded mesh lies exactly on the imported carrier.
//
// Texture inputs: Shader Graph passes UnityTexture2D. Define BURNBAKE_VAT_BARE_TEXTURES before
// including this file to take plain Texture2D objects instead (hand-written shaders), sampled
// through a point-clamp inline sampler.

#ifndef BURNBAKE_VAT_INCLUDED
#define BURNBAKE_VAT_INCLUDED

#ifdef BURNBAKE_VAT_BARE_TEXTURES
#define BBVAT_TEXTURE Texture2D
SamplerState burnbake_vat_point_clamp_sampler;
#define BBVAT_SAMPLE(t, uv) (t).SampleLevel(burnbake_vat_point_clamp_sampler, (uv), 0)
#else
#define BBVAT_TEXTURE UnityTexture2D
#define BBVAT_SAMPLE(t, uv) (t).tex.SampleLevel((t).samplerstate, (uv), 0)
#endif

// The frame index: FrameParam when >= 0 (driven by a parameter: a material property, a
// timeline), else floor(Time * Fps), looped over the frames when Loop > 0.5, else clamped.
void BurnbakeVATFrame_float(float Time, float Fps, float FrameCount, float FrameParam,
                            float Loop, out float Frame)
{
    float f = FrameParam >= 0 ? floor(FrameParam) : floor(Time * Fps);
    if (Loop > 0.5)
        f = f - FrameCount * floor(f / FrameCount);
    Frame = clamp(f, 0, FrameCount - 1);
}

// The bottom-origin texture coordinate of the item whose UV1 (bottom-origin, frame 0) is uv1.
float2 BurnbakeVAT_UV(float2 uv1, float Frame, float FrameCount)
{
    return float2(uv1.x, uv1.y - Frame / FrameCount);
}

float3 BurnbakeVAT_Extent(float3 BoundsMin, float3 BoundsMax)
{
    float3 e = BoundsMax - BoundsMin;
    return e + (float3)(e == 0);  // a flat axis (extent 0 -> 1): the texture holds 0 there
}

// Standard octahedral decoding of e in [-1, 1]^2.
float3 BurnbakeVAT_OctDecode(float2 e)
{
    float3 n = float3(e, 1 - abs(e.x) - abs(e.y));
    if (n.z < 0)
        n.xy = (1 - abs(n.yx)) * float2(n.x >= 0 ? 1 : -1, n.y >= 0 ? 1 : -1);
    return normalize(n);
}

// The mesh: object-space Position and Normal (to the master stack's Vertex Position and
// Normal), Albedo and Emission (linear; through custom interpolators to Base Color and
// Emission). EmissionScale: NAME.json mesh.emission_scale (1 for EXR).
void BurnbakeVAT_float(float2 UV1, float Frame, float FrameCount, float3 BoundsMin,
                       float3 BoundsMax, float EmissionScale, float3 Axis,
                       BBVAT_TEXTURE PositionTex, BBVAT_TEXTURE NormalTex,
                       BBVAT_TEXTURE AlbedoTex, BBVAT_TEXTURE EmissionTex,
                       out float3 Position, out float3 Normal, out float3 Albedo,
                       out float3 Emission)
{
    float2 uv = BurnbakeVAT_UV(UV1, Frame, FrameCount);
    float3 p = BoundsMin + BBVAT_SAMPLE(PositionTex, uv).rgb * BurnbakeVAT_Extent(BoundsMin, BoundsMax);
    float3 n = BurnbakeVAT_OctDecode(BBVAT_SAMPLE(NormalTex, uv).rg * 2 - 1);
    Position = p * Axis;
    Normal = n * Axis;
    Albedo = BBVAT_SAMPLE(AlbedoTex, uv).rgb;
    Emission = BBVAT_SAMPLE(EmissionTex, uv).rgb * EmissionScale;
}

// The sprites (NAME_fire.glb / NAME_smoke.glb): Corner is UV0 (the quad corner in {0,1}^2),
// UV1 the slot's texel. CameraRight and CameraUp: the camera's axes in object space (a
// Transform node, View to Object, Direction, of (1,0,0) and (0,1,0)). Position: the
// billboard corner in object space (a dead slot collapses to a point); Color: rgb emission
// (fire, times ColorScale = emission_scale) or rgb colour and a = opacity (smoke, ColorScale 1).
void BurnbakeVATSprite_float(float2 UV1, float2 Corner, float Frame, float FrameCount,
                             float3 BoundsMin, float3 BoundsMax, float SizeMax,
                             float ColorScale, float3 Axis, float3 CameraRight,
                             float3 CameraUp, BBVAT_TEXTURE PositionTex,
                             BBVAT_TEXTURE ColorTex, out float3 Position, out float4 Color)
{
    float2 uv = BurnbakeVAT_UV(UV1, Frame, FrameCount);
    float4 s = BBVAT_SAMPLE(PositionTex, uv);
    float3 centre = (BoundsMin + s.rgb * BurnbakeVAT_Extent(BoundsMin, BoundsMax)) * Axis;
    float2 offset = (Corner - 0.5) * s.a * SizeMax;
    Position = centre + offset.x * normalize(CameraRight) + offset.y * normalize(CameraUp);
    float4 c = BBVAT_SAMPLE(ColorTex, uv);
    Color = float4(c.rgb * ColorScale, c.a);
}

#endif  // BURNBAKE_VAT_INCLUDED
