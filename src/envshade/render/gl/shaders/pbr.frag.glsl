#version 330 core
// Image-based GGX with the split sum (Karis 2013): Lambert from the irradiance cube plus the
// prefiltered environment at this roughness times (F A + B) from the BRDF table.
// The two prefiltered levels around roughness * (levels - 1) are bound as u_spec0/u_spec1.
// Twin: envshade.shade.pbr.pbr_split_sum.
#include "common.glsl"
uniform samplerCube u_irradiance;
uniform samplerCube u_spec0;
uniform samplerCube u_spec1;
uniform float u_spec_mix;
uniform sampler2D u_lut;
uniform vec3 u_albedo;
uniform float u_roughness;
uniform float u_metalness;

out vec4 frag_color;

void main() {
    vec3 n = surface_normal();
    vec3 v = view_dir();
    float nv = max(dot(n, v), 1e-4);
    vec3 r = reflect(-v, n);
    vec3 f0 = mix(vec3(0.04), u_albedo, u_metalness);
    float m = 1.0 - nv;
    float m5 = m * m * m * m * m;
    vec3 fr = f0 + (max(vec3(1.0 - u_roughness), f0) - f0) * m5;
    vec3 kd = (1.0 - fr) * (1.0 - u_metalness);
    vec3 ne = env_dir(n);
    vec3 re = env_dir(r);
    vec3 diffuse = kd * u_albedo * 0.3183098861837907 * texture(u_irradiance, ne).rgb;
    vec3 pre = mix(texture(u_spec0, re).rgb, texture(u_spec1, re).rgb, u_spec_mix);
    vec2 ab = texture(u_lut, vec2(nv, u_roughness)).rg;
    frag_color = vec4(u_env_intensity * (diffuse + pre * (fr * ab.x + ab.y)), 1.0);
}
