#version 330 core
// Glass: refraction with chromatic dispersion (one index per channel) blended with the
// reflection by Fresnel (fresnel_dielectric: 1 under total internal reflection, where the
// refracted ray falls back to the reflected one, never to a zero-vector lookup).
// u_interfaces = 2: the ray also leaves through the back surface, after Wyman 2005, "An
// approximate image-space approach for interactive refraction": a pre-pass stores the back
// faces' world positions and normals (u_back_pos, u_back_normal; w = 1 where covered); the
// exit point is P + d T with d the distance to the back face seen through this pixel
// (Wyman's d_V, without the d_N blend), and its normal is read where that point projects.
// Twins: envshade.shade.reflect.glass and glass_two_interface.
#include "common.glsl"
#include "fresnel.glsl"
#include "refraction.glsl"
uniform samplerCube u_env;
uniform float u_ior;
uniform float u_dispersion;
uniform vec3 u_tint;
uniform int u_interfaces;
uniform sampler2D u_back_pos;
uniform sampler2D u_back_normal;
uniform mat4 u_view_proj;

out vec4 frag_color;

// The world direction in which the light of one channel (index ior) leaves the glass.
vec3 exit_dir(vec3 i, vec3 n, float ior) {
    vec3 t = refract(i, n, 1.0 / ior);
    if (dot(t, t) == 0.0) return reflect(i, n);  // reflected off the front: never enters
    if (u_interfaces < 2) return t;
    vec4 back = texelFetch(u_back_pos, ivec2(gl_FragCoord.xy), 0);
    if (back.w == 0.0) return t;  // no back face behind this pixel
    vec3 p2 = v_position + length(back.xyz - v_position) * t;
    vec4 c = u_view_proj * vec4(p2, 1.0);
    ivec2 size = textureSize(u_back_normal, 0);
    ivec2 q = ivec2(floor((c.xy / c.w * 0.5 + 0.5) * vec2(size)));
    vec4 bn = texelFetch(u_back_normal, clamp(q, ivec2(0), size - 1), 0);
    if (bn.w == 0.0 || c.w <= 0.0) bn = texelFetch(u_back_normal, ivec2(gl_FragCoord.xy), 0);
    return refract_or_reflect(t, -normalize(bn.xyz), ior);  // glass -> air, normal inward
}

void main() {
    vec3 n = surface_normal();
    vec3 i = -view_dir();
    float f = fresnel_dielectric(i, n, 1.0 / u_ior);
    vec3 refl = texture(u_env, env_dir(reflect(i, n))).rgb;
    vec3 refr;
    refr.r = texture(u_env, env_dir(exit_dir(i, n, u_ior - u_dispersion))).r;
    refr.g = texture(u_env, env_dir(exit_dir(i, n, u_ior))).g;
    refr.b = texture(u_env, env_dir(exit_dir(i, n, u_ior + u_dispersion))).b;
    frag_color = vec4(u_env_intensity * (f * refl + (1.0 - f) * u_tint * refr), 1.0);
}
