#version 330 core
// A soap bubble: a thin film of index u_film_ior and thickness d (nm) in air. Reflectance
// with thin-film interference, the Airy sum over the film's two faces (Born & Wolf 7.6.1)
// with amplitudes r and -r:
//   R(lambda) = 2 F (1 - cos delta) / (1 + F^2 - 2 F cos delta),
//   delta = 4 pi n_f d cos(theta_t) / lambda,
// F the one-face reflectance (Schlick, f0 from n_f), averaged over 4 wavelengths per channel
// (red 600-700, green 500-600, blue 400-500 nm). What is not reflected goes straight through
// (a thin parallel film does not bend the ray): L = R L(reflect(-v)) + (1 - R) L(-v).
// d = u_thickness + u_swirl * (three sines over the world position, drifting with u_time).
// Twin: envshade.shade.film.bubble.
#include "common.glsl"
#include "fresnel.glsl"
uniform samplerCube u_env;
uniform float u_thickness;
uniform float u_film_ior;
uniform float u_swirl;
uniform float u_swirl_scale;
uniform float u_time;

out vec4 frag_color;

float film_thickness(vec3 p) {
    float s = u_swirl_scale;
    float t = 6.283185307179586 * u_time;
    float w = sin(s * dot(p, vec3(0.8, 0.6, 0.0)) + t)
            + sin(1.7 * s * dot(p, vec3(-0.36, 0.48, 0.8)) - t)
            + sin(2.9 * s * dot(p, vec3(0.6, -0.64, 0.48)) + 2.0 * t);
    return max(u_thickness + u_swirl * w / 3.0, 0.0);
}

// Mean film reflectance over 4 wavelengths of [lo, lo + 100) nm.
float film_band(float lo, float F, float path) {
    float r = 0.0;
    for (int k = 0; k < 4; ++k) {
        float lambda = lo + 25.0 * (float(k) + 0.5);
        float cd = cos(12.566370614359172 * path / lambda);
        r += 2.0 * F * (1.0 - cd) / (1.0 + F * F - 2.0 * F * cd);
    }
    return 0.25 * r;
}

void main() {
    vec3 n = surface_normal();
    vec3 v = view_dir();
    float c = clamp(dot(n, v), 0.0, 1.0);
    float eta = 1.0 / u_film_ior;
    float ct = sqrt(1.0 - eta * eta * (1.0 - c * c));
    float F = schlick(c, f0_from_ior(u_film_ior));
    float path = u_film_ior * film_thickness(v_position) * ct;
    vec3 R = vec3(film_band(600.0, F, path), film_band(500.0, F, path), film_band(400.0, F, path));
    vec3 refl = texture(u_env, env_dir(reflect(-v, n))).rgb;
    vec3 thru = texture(u_env, env_dir(-v)).rgb;
    frag_color = vec4(u_env_intensity * (R * refl + (1.0 - R) * thru), 1.0);
}
