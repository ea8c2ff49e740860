#version 330 core
// Reflection mapping: look the environment cube map up with the reflected direction.
uniform samplerCube u_env;
uniform vec3 u_tint;

in vec3 v_reflect;
out vec4 frag_color;

void main() {
    frag_color = vec4(u_tint * texture(u_env, v_reflect).rgb, 1.0);
}
