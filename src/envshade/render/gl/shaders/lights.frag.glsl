#version 330 core
// Directional lights: B = c sum_j max(0, d_j . n) i_j with c = albedo / pi, up to 256 lights
// in a uniform buffer. Twin: envshade.shade.lambert.lambert_lights.
#include "common.glsl"
layout(std140) uniform Lights {
    vec4 u_light_dir[256];
    vec4 u_light_color[256];
};
uniform int u_n_lights;
uniform vec3 u_albedo;

out vec4 frag_color;

void main() {
    vec3 n = env_dir(surface_normal());  // the lights are in the environment's frame
    vec3 e = vec3(0.0);
    for (int j = 0; j < u_n_lights; ++j) {
        e += max(dot(u_light_dir[j].xyz, n), 0.0) * u_light_color[j].rgb;
    }
    frag_color = vec4(u_env_intensity * u_albedo * 0.3183098861837907 * e, 1.0);
}
