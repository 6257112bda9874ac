// burnbake-vat/1 sprite decoder (NAME_fire / NAME_smoke): the body of an Unreal material Custom
// expression, on the sprite carrier (one quad per slot).
// Output Type: CMOT Float 3 (the local-space offset from the carrier's vertex to the billboard
// corner: TransformVector Local -> World into World Position Offset). Additional Output:
// Color (CMOT Float 4: rgb emission for fire, rgb colour and a = opacity for smoke; through a
// VertexInterpolator into Emissive Color / Opacity).
// Inputs, in this order:
//   UV1           float2  TexCoord[1] (the slot's texel)
//   Corner        float2  TexCoord[0] (the quad corner in {0,1}^2)
//   Frame, FrameCount, SwapYZ, UnitScale, FlipV, LocalPosition   as in burnbake_vat_unreal.hlsl
//   BoundsMin, BoundsMax float3, SizeMax float, ColorScale float   NAME.json fire (or smoke):
//                         bounds_min, bounds_max, size_max, emission_scale (smoke: 1)
//   CameraRight, CameraUp float3  the camera's axes in local space (TransformVector View ->
//                         Local of (1,0,0) and (0,1,0))
//   PositionTex, ColorTex Texture Objects (NAME_fire_pos, NAME_fire_col; settings as the mesh's)
// A dead slot (size 0) collapses to its centre.
float v_top = FlipV > 0.5 ? 1 - UV1.y : UV1.y;
float2 uv = float2(UV1.x, v_top + Frame / FrameCount);
if (FlipV > 0.5) uv.y = 1 - uv.y;
float3 extent = BoundsMax - BoundsMin;
extent += (float3)(extent == 0);  // a flat axis: extent 1 (the texture holds 0 there)
float4 s = Texture2DSampleLevel(PositionTex, PositionTexSampler, uv, 0);
float3 centre = BoundsMin + s.rgb * extent;
if (SwapYZ > 0.5) centre = centre.xzy;
float2 offset = (Corner - 0.5) * s.a * SizeMax * UnitScale;
float4 c = Texture2DSampleLevel(ColorTex, ColorTexSampler, uv, 0);
Color = float4(c.rgb * ColorScale, c.a);
return centre * UnitScale + offset.x * normalize(CameraRight) + offset.y * normalize(CameraUp) - LocalPosition;
