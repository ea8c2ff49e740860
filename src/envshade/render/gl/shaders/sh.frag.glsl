#version 330 core
// Lambert from 9 SH irradiance coefficients (Ramamoorthi & Hanrahan 2001): (albedo/pi) E(n),
// with E clamped at 0: nine coefficients cannot hold a sun, and their ringing goes negative
// opposite it (irradiance never does). Twin: envshade.shade.lambert.lambert_sh.
#include "common.glsl"
#include "sh.glsl"
uniform vec3 u_sh[9];
uniform vec3 u_albedo;

out vec4 frag_color;

void main() {
    vec3 n = env_dir(surface_normal());
    vec3 e = u_env_intensity * max(sh9_eval(u_sh, n), 0.0);
    frag_color = vec4(u_albedo * 0.3183098861837907 * e, 1.0);
}
