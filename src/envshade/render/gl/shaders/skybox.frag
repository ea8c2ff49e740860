#version 330 core
// Background: the environment seen in the direction of each pixel.
uniform samplerCube u_env;

in vec3 v_dir;
out vec4 frag_color;

void main() {
    frag_color = vec4(texture(u_env, normalize(v_dir)).rgb, 1.0);
}
