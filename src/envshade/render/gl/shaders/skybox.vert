#version 330 core
// Full-screen triangle at the far plane; the world direction of each pixel is interpolated.
uniform mat4 u_inv_view_proj_rot;  // inverse of (projection * rotation part of the view)

out vec3 v_dir;

void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    vec4 w = u_inv_view_proj_rot * vec4(p, 1.0, 1.0);
    v_dir = w.xyz / w.w;
    gl_Position = vec4(p, 1.0, 1.0);
}
