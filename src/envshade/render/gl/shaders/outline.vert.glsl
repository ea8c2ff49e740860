#version 330 core
// Inverted-hull outline: back faces pushed out along the normal by a constant screen width.
uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_view_proj;
uniform vec2 u_viewport;  // pixels
uniform float u_width;    // pixels

in vec3 in_position;
in vec3 in_normal;

void main() {
    vec4 clip = u_view_proj * (u_model * vec4(in_position, 1.0));
    vec3 n = normalize(u_normal_matrix * in_normal);
    vec2 dir = (u_view_proj * vec4(n, 0.0)).xy * u_viewport;
    float len = length(dir);
    dir = len > 0.0 ? dir / len : vec2(0.0);
    clip.xy += dir * (2.0 * u_width / u_viewport) * clip.w;
    gl_Position = clip;
}
