#version 300 es
// burnbake-vat/1 mesh shading for the web player: the preview's key light, sky fill and bounce
// on the albedo, plus the emission; exposed, the ACES film curve, sRGB (the preview's look).
precision highp float;

in vec3 v_world;
in vec3 v_normal;
in vec3 v_albedo;
in vec3 v_emission;

uniform int u_has_normals;  // 0: flat normals from the screen-space derivatives
uniform vec3 u_up;          // world up
uniform vec3 u_eye;         // the camera's position, world space
uniform vec3 u_key_direction;  // towards the key light
uniform vec3 u_key_color;
uniform vec3 u_sky_color;
uniform vec3 u_bounce_color;
uniform float u_exposure_scale;  // 2^exposure

out vec4 out_color;

vec3 filmic(vec3 x) {  // Narkowicz's ACES fit, as the preview's tone map
    x = max(x, vec3(0.0));
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

vec3 srgb_encode(vec3 v) {
    return mix(12.92 * v, 1.055 * pow(v, vec3(1.0 / 2.4)) - 0.055, vec3(greaterThan(v, vec3(0.0031308))));
}

void main() {
    vec3 flat_normal = normalize(cross(dFdx(v_world), dFdy(v_world)));
    vec3 n = u_has_normals != 0 ? normalize(v_normal) : flat_normal;
    if (dot(n, u_eye - v_world) < 0.0) n = -n;  // two-sided: lit on the side the camera sees
    float key = max(dot(n, u_key_direction), 0.0);
    vec3 fill = mix(u_bounce_color, u_sky_color, 0.5 + 0.5 * dot(n, u_up));
    vec3 linear = v_albedo * (key * u_key_color + fill) + v_emission;
    out_color = vec4(srgb_encode(filmic(linear * u_exposure_scale)), 1.0);
}
