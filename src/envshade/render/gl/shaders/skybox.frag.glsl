#version 330 core
// Background: the environment seen in the direction of each pixel.
uniform samplerCube u_env;
uniform mat4 u_inv_view_proj_rot;  // inverse of (projection * rotation part of the view)
uniform mat3 u_env_rotation;       // world -> environment frame (see common.glsl)
uniform float u_env_intensity;

in vec2 v_ndc;
out vec4 frag_color;

void main() {
    vec4 w = u_inv_view_proj_rot * vec4(v_ndc, 1.0, 1.0);
#ifdef ENV_IDENTITY
    vec3 d = w.xyz / w.w;  // see common.glsl
#else
    vec3 d = u_env_rotation * (w.xyz / w.w);
#endif
    frag_color = vec4(u_env_intensity * texture(u_env, d).rgb, 1.0);
}
