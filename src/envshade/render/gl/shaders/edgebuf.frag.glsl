#version 330 core
// Edge pre-pass: shading normal and eye depth in one float target (depth 0: background).
#include "common.glsl"
uniform vec3 u_forward;

out vec4 g_normal_depth;

void main() {
    g_normal_depth = vec4(surface_normal(), dot(v_position - u_camera_pos, u_forward));
}
