#version 330 core
// The floor's skybox: the environment in each pixel's direction.
uniform samplerCube env; uniform mat4 inv_vp;
in vec2 ndc; out vec4 c;
void main() { vec4 w = inv_vp * vec4(ndc, 1.0, 1.0); c = vec4(texture(env, w.xyz / w.w).rgb, 1.0); }
