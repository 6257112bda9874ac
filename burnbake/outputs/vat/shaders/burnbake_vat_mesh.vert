#version 300 es
// burnbake-vat/1 mesh: the carrier's TEXCOORD_1 picks each vertex's texels; positions,
// normals, albedo and emission come from the textures at the frame (u_frame >= 0: a
// parameter; else floor(u_time * u_fps) clamped to the frames).
precision highp float;
precision highp int;
precision highp sampler2D;

//#include burnbake_vat.glsl

layout(location = 0) in vec2 a_uv1;  // TEXCOORD_1

uniform sampler2D u_pos;  // NAME_pos
uniform sampler2D u_nrm;  // NAME_nrm (a 1x1 stand-in where the export has none)
uniform sampler2D u_col;  // NAME_col
uniform sampler2D u_emi;  // NAME_emi
uniform vec3 u_bounds_min;
uniform vec3 u_bounds_max;
uniform float u_emission_scale;
uniform int u_frame_count;
uniform int u_frame;
uniform float u_time;
uniform float u_fps;
uniform mat4 u_model;
uniform mat4 u_view_proj;

out vec3 v_world;
out vec3 v_normal;
out vec3 v_albedo;
out vec3 v_emission;

void main() {
    int f = u_frame >= 0 ? min(u_frame, u_frame_count - 1)
                         : bbvat_frame_from_time(u_time, u_fps, u_frame_count);
    ivec2 texel = bbvat_texel(a_uv1, f, u_frame_count, textureSize(u_pos, 0));
    vec3 p = bbvat_position(u_pos, texel, u_bounds_min, u_bounds_max);
    vec4 world = u_model * vec4(p, 1.0);
    v_world = world.xyz;
    v_normal = mat3(u_model) * bbvat_normal(u_nrm, texel);
    v_albedo = bbvat_fetch(u_col, texel).rgb;
    v_emission = bbvat_emission(u_emi, texel, u_emission_scale);
    gl_Position = u_view_proj * world;
}
