#version 300 es
// burnbake-vat/1 sprites for the web player: a soft round spot. Fire: its emission, blended
// additively (ONE, ONE); smoke: its colour lit by the sky fill, with its opacity, blended as
// premultiplied alpha (ONE, ONE_MINUS_SRC_ALPHA).
precision highp float;

in vec2 v_corner;
in vec4 v_color;

uniform int u_additive;  // 1: fire, 0: smoke
uniform vec3 u_sky_color;
uniform float u_exposure_scale;

out vec4 out_color;

vec3 filmic(vec3 x) {
    x = max(x, vec3(0.0));
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

vec3 srgb_encode(vec3 v) {
    return mix(12.92 * v, 1.055 * pow(v, vec3(1.0 / 2.4)) - 0.055, vec3(greaterThan(v, vec3(0.0031308))));
}

void main() {
    vec2 d = v_corner * 2.0 - 1.0;
    float spot = clamp(1.0 - dot(d, d), 0.0, 1.0);
    spot *= spot;
    if (u_additive != 0) {
        out_color = vec4(srgb_encode(filmic(v_color.rgb * spot * u_exposure_scale)), 0.0);
    } else {
        float alpha = clamp(v_color.a * spot, 0.0, 1.0);
        vec3 lit = v_color.rgb * (u_sky_color + vec3(0.5));
        out_color = vec4(srgb_encode(filmic(lit * u_exposure_scale)) * alpha, alpha);
    }
}
