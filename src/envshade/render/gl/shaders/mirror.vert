#version 330 core
// Reflection mapping, per vertex: the view direction and reflect(view, normal) in world space.
uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_view_proj;
uniform vec3 u_camera_pos;

in vec3 in_position;
in vec3 in_normal;

out vec3 v_reflect;

void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    vec3 n = normalize(u_normal_matrix * in_normal);
    vec3 view = normalize(world.xyz - u_camera_pos);
    v_reflect = reflect(view, n);
    gl_Position = u_view_proj * world;
}
