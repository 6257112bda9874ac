#version 300 es
// burnbake-vat/1 sprites (fire or smoke): one quad per slot; TEXCOORD_0 the corner, TEXCOORD_1
// the slot's texel at frame 0. Each quad faces the camera; a dead slot (size 0) collapses.
precision highp float;
precision highp int;
precision highp sampler2D;

//#include burnbake_vat.glsl

layout(location = 0) in vec2 a_uv1;     // TEXCOORD_1
layout(location = 1) in vec2 a_corner;  // TEXCOORD_0

uniform sampler2D u_pos;  // NAME_fire_pos or NAME_smoke_pos
uniform sampler2D u_col;  // NAME_fire_col or NAME_smoke_col
uniform vec3 u_bounds_min;
uniform vec3 u_bounds_max;
uniform float u_size_max;
uniform float u_emission_scale;  // fire's colour scale (png16); 1 for smoke
uniform int u_frame_count;
uniform int u_frame;
uniform float u_time;
uniform float u_fps;
uniform mat4 u_model;
uniform mat4 u_view_proj;
uniform vec3 u_camera_right;  // world space
uniform vec3 u_camera_up;

out vec2 v_corner;
out vec4 v_color;

void main() {
    int f = u_frame >= 0 ? min(u_frame, u_frame_count - 1)
                         : bbvat_frame_from_time(u_time, u_fps, u_frame_count);
    ivec2 texel = bbvat_texel(a_uv1, f, u_frame_count, textureSize(u_pos, 0));
    vec4 sprite = bbvat_sprite(u_pos, texel, u_bounds_min, u_bounds_max, u_size_max);
    vec4 centre = u_model * vec4(sprite.xyz, 1.0);
    float scale = length(mat3(u_model)[0]);  // sizes are in the model's units
    vec3 world = bbvat_billboard(vec4(centre.xyz, sprite.w * scale), a_corner,
                                 u_camera_right, u_camera_up);
    vec4 c = bbvat_fetch(u_col, texel);
    v_color = vec4(c.rgb * u_emission_scale, c.a);
    v_corner = a_corner;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
