// burnbake-vat/1 decoder, GLSL ES 3.00 (WebGL 2). Paste above a vertex shader's main(), after
// `precision highp float; precision highp int; precision highp sampler2D;`.
// Layout (NAME.json "lookup"): item i (vertex or particle slot) of frame f sits at
// column = i % W, row = f * R + i / W, row 0 the image's top row; R = rows a frame, F frames,
// texture height H = F * R. TEXCOORD_1 holds ((i % W + 0.5) / W, (i / W + 0.5) / H): frame 0.

// The frame index a time gives: f = clamp(floor(time * fps), 0, F - 1).
int bbvat_frame_from_time(float time_seconds, float fps, int frame_count) {
    return clamp(int(floor(time_seconds * fps)), 0, frame_count - 1);
}

// The integer texel of the item whose TEXCOORD_1 is uv1, at frame index f. size is
// textureSize(tex, 0) = (W, F * R); texelFetch's row 0 is the first row uploaded, which is
// the image's top row when the rows are uploaded in file order (the player does).
ivec2 bbvat_texel(vec2 uv1, int f, int frame_count, ivec2 size) {
    int rows_per_frame = size.y / frame_count;
    int column = int(uv1.x * float(size.x));
    int row_in_frame = int(uv1.y * float(size.y));
    return ivec2(column, f * rows_per_frame + row_in_frame);
}

// A texel of tex, clamped into it (a 1x1 stand-in texture serves any texel).
vec4 bbvat_fetch(sampler2D tex, ivec2 texel) {
    return texelFetch(tex, min(texel, textureSize(tex, 0) - 1), 0);
}

// position = bounds_min + rgb * extent (extent 1 on a flat axis: the texture holds 0 there).
vec3 bbvat_position(sampler2D pos_tex, ivec2 texel, vec3 bounds_min, vec3 bounds_max) {
    vec3 extent = bounds_max - bounds_min;
    extent = mix(extent, vec3(1.0), vec3(equal(extent, vec3(0.0))));
    return bounds_min + bbvat_fetch(pos_tex, texel).rgb * extent;
}

// Standard octahedral decoding of e in [-1, 1]^2 to a unit vector.
vec3 bbvat_oct_decode(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) {
        vec2 s = vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
        n.xy = (1.0 - abs(n.yx)) * s;
    }
    return normalize(n);
}

// normal = oct_decode(rg * 2 - 1).
vec3 bbvat_normal(sampler2D nrm_tex, ivec2 texel) {
    return bbvat_oct_decode(bbvat_fetch(nrm_tex, texel).rg * 2.0 - 1.0);
}

// emission = rgb * emission_scale (1 for EXR; png16's JSON gives the scale).
vec3 bbvat_emission(sampler2D emi_tex, ivec2 texel, float emission_scale) {
    return bbvat_fetch(emi_tex, texel).rgb * emission_scale;
}

// A sprite slot: xyz the centre (within the pool's bounds), w the full width in world units
// (0: a dead slot).
vec4 bbvat_sprite(sampler2D pos_tex, ivec2 texel, vec3 bounds_min, vec3 bounds_max,
                  float size_max) {
    vec4 t = bbvat_fetch(pos_tex, texel);
    vec3 extent = bounds_max - bounds_min;
    extent = mix(extent, vec3(1.0), vec3(equal(extent, vec3(0.0))));
    return vec4(bounds_min + t.rgb * extent, t.a * size_max);
}

// The world position of a billboard corner (TEXCOORD_0 in {0,1}^2) facing the camera, whose
// right and up are given in world space; a dead slot (size 0) collapses to its centre.
vec3 bbvat_billboard(vec4 sprite, vec2 corner, vec3 camera_right, vec3 camera_up) {
    vec2 offset = (corner - 0.5) * sprite.w;
    return sprite.xyz + offset.x * camera_right + offset.y * camera_up;
}
