#version 330 core
// Reflection mapping per pixel: L(reflect(-v, n)), optional tint and Fresnel.
// Twin: envshade.shade.reflect.mirror.
#include "common.glsl"
#include "fresnel.glsl"
uniform samplerCube u_env;
uniform vec3 u_tint;
uniform float u_fresnel;
uniform float u_f0;

out vec4 frag_color;

void main() {
    vec3 n = surface_normal();
    vec3 v = view_dir();
    vec3 r = reflect(-v, n);
    float w = u_fresnel > 0.0 ? mix(1.0, schlick(dot(n, v), u_f0), u_fresnel) : 1.0;
    frag_color = vec4(u_env_intensity * u_tint * w * texture(u_env, env_dir(r)).rgb, 1.0);
}
