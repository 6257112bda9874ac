// burnbake-vat/1 mesh decoder: the body of an Unreal material Custom expression.
// Output Type: CMOT Float 3 (the local-space offset: through TransformVector Local -> World into
// World Position Offset). Additional Outputs (CMOT Float 3 each): Normal (local; TransformVector
// Local -> World, then a VertexInterpolator into Normal with Tangent Space Normal off), Albedo
// and Emission (linear; each through a VertexInterpolator into Base Color and Emissive Color).
// Inputs, in this order:
//   UV1           float2  TexCoord[1] (the carrier's TEXCOORD_1)
//   Frame         float   the frame index: a scalar parameter, or floor(Time * Fps) (see docs)
//   FrameCount    float   NAME.json frame_count
//   BoundsMin     float3  NAME.json mesh.bounds_min
//   BoundsMax     float3  NAME.json mesh.bounds_max
//   EmissionScale float   NAME.json mesh.emission_scale (1 for EXR)
//   SwapYZ        float   1 where the importer turned the glTF's Y-up into Unreal's Z-up by
//                         swapping y and z (the glTF importer does), else 0
//   UnitScale     float   the importer's scale of the carrier (100: glTF metres to centimetres)
//   FlipV         float   0: Unreal's v = 0 is the image's top row, as glTF's (the glTF
//                         importer keeps v); 1 where the importer flipped v
//   LocalPosition float3  Pre-Skinned Local Position (the carrier's rest vertex)
//   PositionTex, NormalTex, AlbedoTex, EmissionTex   Texture Objects (NAME_pos, _nrm, _col,
//                         _emi: sRGB off, Compression HDR (RGBA16F), No Mipmaps, Filter Nearest)
// At frame 0 the offset is ~0 (the carrier is the rest mesh): a quick check of the axis inputs.
float v_top = FlipV > 0.5 ? 1 - UV1.y : UV1.y;
float2 uv = float2(UV1.x, v_top + Frame / FrameCount);
if (FlipV > 0.5) uv.y = 1 - uv.y;
float3 extent = BoundsMax - BoundsMin;
extent += (float3)(extent == 0);  // a flat axis: extent 1 (the texture holds 0 there)
float3 p = BoundsMin + Texture2DSampleLevel(PositionTex, PositionTexSampler, uv, 0).rgb * extent;
float2 e = Texture2DSampleLevel(NormalTex, NormalTexSampler, uv, 0).rg * 2 - 1;
float3 n = float3(e, 1 - abs(e.x) - abs(e.y));
if (n.z < 0) n.xy = (1 - abs(n.yx)) * float2(n.x >= 0 ? 1 : -1, n.y >= 0 ? 1 : -1);
n = normalize(n);
if (SwapYZ > 0.5) { p = p.xzy; n = n.xzy; }
Normal = n;
Albedo = Texture2DSampleLevel(AlbedoTex, AlbedoTexSampler, uv, 0).rgb;
Emission = Texture2DSampleLevel(EmissionTex, EmissionTexSampler, uv, 0).rgb * EmissionScale;
return p * UnitScale - LocalPosition;
