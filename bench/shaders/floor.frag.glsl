#version 330 core
uniform samplerCube env; uniform vec3 eye;
in vec3 vp; in vec3 vn; out vec4 c;
void main() { c = vec4(texture(env, reflect(normalize(vp - eye), normalize(vn))).rgb, 1.0); }
