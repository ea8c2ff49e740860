#version 330 core
// Full-screen triangle for the cube-lookup probe (tests compare it with envshade.envmap).
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    gl_Position = vec4(p, 0.0, 1.0);
}
