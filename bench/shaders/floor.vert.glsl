#version 330 core
// The floor program of bench/render.py: the least a cube-reflection draw can do.
uniform mat4 mvp; uniform vec3 eye;
in vec3 p; in vec3 n; out vec3 vp; out vec3 vn;
void main() { vp = p; vn = n; gl_Position = mvp * vec4(p, 1.0); }
