#version 330 core
// Screen-space edges with coverage (anti-aliased): every output pixel runs the edge test on
// its u_ss x u_ss fine pixels of the pre-pass and draws u_color with alpha = the fraction
// that are edges. A fine pixel is an edge when, against one of its four neighbours u_width
// fine pixels away (clamped to the image), coverage differs, or both are covered and
//   the plane distance max(|n_a . (P_b - P_a)|, |n_b . (P_a - P_b)|) / min(depth) exceeds
//   u_depth_threshold (an occlusion step, however shallow, e.g. the teapot's lid; on a smooth
//   surface the neighbour lies in the tangent plane, so the test does not depend on the
//   resolution), or 1 - n_a . n_b exceeds u_normal_threshold (a crease).
// Eye positions are rebuilt from the depth: P = d (ndc.x / P00, ndc.y / P11, -1) for the
// symmetric perspective P (render.camera.perspective).
// Twin: envshade.shade.toon.screen_edges and edge_coverage.
uniform sampler2D u_gnormal;  // xyz eye normal, w eye depth (0: not covered)
uniform int u_width;          // in fine pixels
uniform int u_ss;
uniform float u_depth_threshold;
uniform float u_normal_threshold;
uniform vec3 u_color;
uniform vec2 u_ndc_to_eye;    // (1 / P00, 1 / P11)

out vec4 frag_color;

vec3 eye_pos(ivec2 q, float depth, vec2 size) {
    vec2 ndc = (vec2(q) + 0.5) / size * 2.0 - 1.0;
    return depth * vec3(ndc * u_ndc_to_eye, -1.0);
}

bool differs(vec4 a, vec3 pa, ivec2 q, ivec2 size) {
    q = clamp(q, ivec2(0), size - 1);
    vec4 b = texelFetch(u_gnormal, q, 0);
    if ((a.w > 0.0) != (b.w > 0.0)) return true;
    if (a.w <= 0.0) return false;
    vec3 pb = eye_pos(q, b.w, vec2(size));
    vec3 d = pb - pa;
    float plane = max(abs(dot(a.xyz, d)), abs(dot(b.xyz, d)));
    if (plane > u_depth_threshold * min(a.w, b.w)) return true;
    return 1.0 - dot(a.xyz, b.xyz) > u_normal_threshold;
}

bool is_edge(ivec2 p, ivec2 size, int k) {
    vec4 a = texelFetch(u_gnormal, p, 0);
    vec3 pa = a.w > 0.0 ? eye_pos(p, a.w, vec2(size)) : vec3(0.0);
    return differs(a, pa, p + ivec2(k, 0), size) || differs(a, pa, p - ivec2(k, 0), size)
        || differs(a, pa, p + ivec2(0, k), size) || differs(a, pa, p - ivec2(0, k), size);
}

void main() {
    ivec2 size = textureSize(u_gnormal, 0);
    ivec2 base = ivec2(gl_FragCoord.xy) * u_ss;
    int k = max(u_width, 1);
    int hits = 0;
    for (int j = 0; j < u_ss; ++j) {
        for (int i = 0; i < u_ss; ++i) {
            hits += is_edge(base + ivec2(i, j), size, k) ? 1 : 0;
        }
    }
    if (hits == 0) discard;
    frag_color = vec4(u_color, float(hits) / float(u_ss * u_ss));
}
