#version 330 core
// The course's toon shader: c = e (d + s), e = edge_ramp(max(0, n.v)),
// d = diffuse_ramp(n.L), s = specular_ramp((n.h)^shininess), ramps are W x 1 textures.
// Twin: envshade.shade.toon.toon.
#include "common.glsl"
uniform sampler2D u_diffuse_ramp;
uniform sampler2D u_specular_ramp;
uniform sampler2D u_edge_ramp;
uniform vec3 u_light_dir;
uniform float u_shininess;

out vec4 frag_color;

vec3 ramp(sampler2D t, float x) {
    return texture(t, vec2(clamp(x, 0.0, 1.0), 0.5)).rgb;
}

void main() {
    vec3 n = surface_normal();
    vec3 v = view_dir();
    vec3 l = normalize(u_light_dir);
    vec3 h = normalize(l + v);
    vec3 e = ramp(u_edge_ramp, max(dot(n, v), 0.0));
    vec3 d = ramp(u_diffuse_ramp, dot(n, l));
    vec3 s = ramp(u_specular_ramp, pow(max(dot(n, h), 0.0), u_shininess));
    frag_color = vec4(e * (d + s), 1.0);
}
