// burnbake-vat/1 fire sprites for Godot 4: put on NAME_fire.glb as a ShaderMaterial; uniforms
// from NAME.json "fire". Each quad faces the camera; a dead slot (size 0) collapses.
shader_type spatial;
render_mode blend_add, unshaded, cull_disabled, depth_draw_never, shadows_disabled;

#include "burnbake_vat.gdshaderinc"

uniform sampler2D position_texture : filter_nearest, repeat_disable;  // NAME_fire_pos
uniform sampler2D color_texture : filter_nearest, repeat_disable;     // NAME_fire_col
uniform vec3 bounds_min;
uniform vec3 bounds_max;
uniform float size_max = 1.0;
uniform float emission_scale = 1.0;  // fire.emission_scale (1 for EXR)
uniform int frame_count = 1;
uniform float fps = 24.0;
uniform int frame = -1;
uniform bool loop = true;
uniform float time_offset = 0.0;

varying vec3 vat_color;

void vertex() {
	int f = bbvat_frame(frame, TIME - time_offset, fps, frame_count, loop);
	ivec2 texel = bbvat_texel(UV2, f, frame_count, textureSize(position_texture, 0));
	vec4 s = texelFetch(position_texture, texel, 0);
	VERTEX = bbvat_billboard(s, bounds_min, bounds_max, size_max, UV, MODEL_MATRIX, INV_VIEW_MATRIX);
	vat_color = texelFetch(color_texture, texel, 0).rgb * emission_scale;
}

void fragment() {
	vec2 d = UV * 2.0 - 1.0;
	float spot = clamp(1.0 - dot(d, d), 0.0, 1.0);
	ALBEDO = vat_color * spot * spot;
}
