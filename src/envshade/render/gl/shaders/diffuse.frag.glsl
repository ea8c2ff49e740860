#version 330 core
// Lambert from the irradiance cube map: one lookup by the normal, (albedo / pi) E(n).
// Twin: envshade.shade.lambert.lambert_irradiance.
#include "common.glsl"
uniform samplerCube u_irradiance;
uniform vec3 u_albedo;

out vec4 frag_color;

void main() {
    vec3 n = env_dir(surface_normal());
    vec3 e = u_env_intensity * texture(u_irradiance, n).rgb;
    frag_color = vec4(u_albedo * 0.3183098861837907 * e, 1.0);
}
