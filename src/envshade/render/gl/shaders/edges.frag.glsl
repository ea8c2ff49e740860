#version 330 core
// Screen-space edges from the pre-pass: coverage changes, relative depth jumps and normal
// bends against the four neighbours u_width pixels away (clamped to the image).
// Twin: envshade.shade.toon.screen_edges.
uniform sampler2D u_gnormal;  // xyz normal, w eye depth (0: not covered)
uniform int u_width;
uniform float u_depth_threshold;
uniform float u_normal_threshold;
uniform vec3 u_color;

out vec4 frag_color;

bool differs(vec4 a, ivec2 q, ivec2 size) {
    vec4 b = texelFetch(u_gnormal, clamp(q, ivec2(0), size - 1), 0);
    if ((a.w > 0.0) != (b.w > 0.0)) return true;
    if (a.w <= 0.0) return false;
    if (abs(a.w - b.w) > u_depth_threshold * min(a.w, b.w)) return true;
    return 1.0 - dot(a.xyz, b.xyz) > u_normal_threshold;
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(u_gnormal, 0);
    vec4 a = texelFetch(u_gnormal, p, 0);
    int k = max(u_width, 1);
    if (differs(a, p + ivec2(k, 0), size) || differs(a, p - ivec2(k, 0), size)
        || differs(a, p + ivec2(0, k), size) || differs(a, p - ivec2(0, k), size)) {
        frag_color = vec4(u_color, 1.0);
    } else {
        discard;
    }
}
