#version 330 core
// Every surface program's vertex stage: world position and normal for per-pixel shading.
uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_view_proj;

in vec3 in_position;
in vec3 in_normal;

out vec3 v_position;
out vec3 v_normal;

void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    v_position = world.xyz;
    v_normal = u_normal_matrix * in_normal;
    gl_Position = u_view_proj * world;
}
