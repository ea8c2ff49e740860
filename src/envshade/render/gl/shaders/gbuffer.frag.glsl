#version 330 core
// G-buffer: world position + coverage, shading normal + eye depth, view direction + object id.
#include "common.glsl"
uniform vec3 u_forward;
uniform float u_object_id;

layout(location = 0) out vec4 g_position;
layout(location = 1) out vec4 g_normal;
layout(location = 2) out vec4 g_view;

void main() {
    g_position = vec4(v_position, 1.0);
    g_normal = vec4(surface_normal(), dot(v_position - u_camera_pos, u_forward));
    g_view = vec4(view_dir(), u_object_id);
}
