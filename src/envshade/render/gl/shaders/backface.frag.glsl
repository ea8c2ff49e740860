#version 330 core
// Back-face pre-pass of two-interface glass (drawn with front faces culled): the nearest
// back face's world position and its outward normal, w = 1 where covered.
in vec3 v_position;
in vec3 v_normal;

layout(location = 0) out vec4 b_position;
layout(location = 1) out vec4 b_normal;

void main() {
    b_position = vec4(v_position, 1.0);
    b_normal = vec4(normalize(v_normal), 1.0);
}
