// burnbake-vat/1 decoder for Godot 4 (included by burnbake_vat*.gdshader). The layout is
// NAME.json's "lookup": item i (vertex or particle slot) of frame f sits at column i % W,
// row f * R + i / W, row 0 the image's top row. Godot's glTF importer gives TEXCOORD_1 as UV2
// and keeps glTF's top-left origin, so UV2 is the item's texel at frame 0 as it is.

// The frame index: frame_param when >= 0 (driven by a parameter: an AnimationPlayer track,
// a script), else floor(seconds * fps), looped or clamped to the frames.
int bbvat_frame(int frame_param, float seconds, float fps, int frame_count, bool loop) {
	int f = frame_param >= 0 ? frame_param : int(floor(seconds * fps));
	if (loop) {
		f = f % frame_count;
		f = f < 0 ? f + frame_count : f;
	}
	return clamp(f, 0, frame_count - 1);
}

// The integer texel of the item whose UV2 is uv2, at frame index f; size = (W, F * R).
ivec2 bbvat_texel(vec2 uv2, int f, int frame_count, ivec2 size) {
	int rows_per_frame = size.y / frame_count;
	return ivec2(int(uv2.x * float(size.x)), f * rows_per_frame + int(uv2.y * float(size.y)));
}

vec3 bbvat_extent(vec3 bounds_min, vec3 bounds_max) {
	vec3 e = bounds_max - bounds_min;
	return mix(e, vec3(1.0), vec3(equal(e, vec3(0.0))));  // a flat axis: the texture holds 0
}

// Standard octahedral decoding of e in [-1, 1]^2.
vec3 bbvat_oct_decode(vec2 e) {
	vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
	if (n.z < 0.0) {
		n.xy = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
	}
	return normalize(n);
}

// A sprite slot's billboard corner in model space: s is its position texel (rgb the centre in
// the pool's bounds, a = size / size_max), corner the quad corner (UV, in {0,1}^2); the quad
// faces the camera (inv_view: INV_VIEW_MATRIX, model: MODEL_MATRIX). Size 0 (a dead slot)
// collapses the quad to its centre.
vec3 bbvat_billboard(vec4 s, vec3 bounds_min, vec3 bounds_max, float size_max, vec2 corner,
		mat4 model, mat4 inv_view) {
	mat3 world_to_model = inverse(mat3(model));
	vec3 right = normalize(world_to_model * inv_view[0].xyz);
	vec3 up = normalize(world_to_model * inv_view[1].xyz);
	vec2 offset = (corner - 0.5) * s.a * size_max;
	return bounds_min + s.rgb * bbvat_extent(bounds_min, bounds_max) + offset.x * right + offset.y * up;
}
