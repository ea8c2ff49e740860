#version 330 core
// Background: the environment seen in the direction of each pixel.
uniform samplerCube u_env;
uniform mat4 u_inv_view_proj_rot;  // inverse of (projection * rotation part of the view)

in vec2 v_ndc;
out vec4 frag_color;

void main() {
    vec4 w = u_inv_view_proj_rot * vec4(v_ndc, 1.0, 1.0);
    frag_color = vec4(texture(u_env, w.xyz / w.w).rgb, 1.0);
}
