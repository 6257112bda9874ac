// burnbake-vat/1 mesh for Godot 4: put on the carrier (NAME.glb) as a ShaderMaterial; set the
// uniforms from NAME.json. Import the textures with Compress Mode Lossless, Mipmaps off, and
// give the MeshInstance3D a Custom AABB of the JSON's mesh bounds (the carrier's own box is
// the rest pose's). Positions are in the cache's axes, as the carrier stores them.
shader_type spatial;
render_mode cull_disabled;  // burnt shells open up: both sides show

#include "burnbake_vat.gdshaderinc"

uniform sampler2D position_texture : filter_nearest, repeat_disable;  // NAME_pos
uniform sampler2D normal_texture : filter_nearest, repeat_disable;    // NAME_nrm
uniform sampler2D albedo_texture : filter_nearest, repeat_disable;    // NAME_col (linear)
uniform sampler2D emission_texture : filter_nearest, repeat_disable;  // NAME_emi (linear HDR)
uniform vec3 bounds_min;
uniform vec3 bounds_max;
uniform int frame_count = 1;
uniform float fps = 24.0;
uniform int frame = -1;  // >= 0: show this frame index; -1: play by TIME
uniform bool loop = true;
uniform float time_offset = 0.0;  // seconds subtracted from TIME (start the burn later)
uniform float emission_scale = 1.0;  // mesh.emission_scale (1 for EXR)
uniform float emission_energy = 1.0;

varying vec3 vat_albedo;
varying vec3 vat_emission;

void vertex() {
	int f = bbvat_frame(frame, TIME - time_offset, fps, frame_count, loop);
	ivec2 texel = bbvat_texel(UV2, f, frame_count, textureSize(position_texture, 0));
	VERTEX = bounds_min + texelFetch(position_texture, texel, 0).rgb * bbvat_extent(bounds_min, bounds_max);
	NORMAL = bbvat_oct_decode(texelFetch(normal_texture, texel, 0).rg * 2.0 - 1.0);
	vat_albedo = texelFetch(albedo_texture, texel, 0).rgb;
	vat_emission = texelFetch(emission_texture, texel, 0).rgb * emission_scale;
}

void fragment() {
	ALBEDO = vat_albedo;
	EMISSION = vat_emission * emission_energy;
	ROUGHNESS = 0.8;
}
