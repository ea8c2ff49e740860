#version 330 core
// Edge pre-pass (drawn at EDGE_SUPERSAMPLE times the image size): the shading normal in eye
// space and the eye depth in one float target (depth 0: background). Positions are rebuilt
// from the depth in edges.frag.glsl.
#include "common.glsl"
uniform vec3 u_forward;
uniform mat3 u_view_rot;  // world -> eye rotation

out vec4 g_normal_depth;

void main() {
    g_normal_depth = vec4(u_view_rot * surface_normal(), dot(v_position - u_camera_pos, u_forward));
}
