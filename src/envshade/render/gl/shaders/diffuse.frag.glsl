#version 330 core
// Lambert from the irradiance cube map: one lookup by the normal, (albedo / pi) E(n).
// Twin: envshade.shade.lambert.lambert_irradiance.
#include "common.glsl"
uniform samplerCube u_irradiance;
uniform vec3 u_albedo;

out vec4 frag_color;

void main() {
    vec3 n = surface_normal();
    frag_color = vec4(u_albedo * 0.3183098861837907 * texture(u_irradiance, n).rgb, 1.0);
}
