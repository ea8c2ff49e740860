#version 330 core
// Refraction with chromatic dispersion (one index per channel), blended with the reflection
// by Schlick's Fresnel. Twin: envshade.shade.reflect.glass.
#include "common.glsl"
#include "fresnel.glsl"
uniform samplerCube u_env;
uniform float u_ior;
uniform float u_dispersion;
uniform vec3 u_tint;

out vec4 frag_color;

void main() {
    vec3 n = surface_normal();
    vec3 v = view_dir();
    vec3 i = -v;
    float f = schlick(dot(n, v), f0_from_ior(u_ior));
    vec3 refl = texture(u_env, env_dir(reflect(i, n))).rgb;
    vec3 refr;
    refr.r = texture(u_env, env_dir(refract(i, n, 1.0 / (u_ior - u_dispersion)))).r;
    refr.g = texture(u_env, env_dir(refract(i, n, 1.0 / u_ior))).g;
    refr.b = texture(u_env, env_dir(refract(i, n, 1.0 / (u_ior + u_dispersion)))).b;
    frag_color = vec4(u_env_intensity * (f * refl + (1.0 - f) * u_tint * refr), 1.0);
}
