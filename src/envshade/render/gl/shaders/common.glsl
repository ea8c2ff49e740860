// Shared fragment inputs: world position and normal from mesh.vert.glsl, the eye position.
uniform vec3 u_camera_pos;

in vec3 v_position;
in vec3 v_normal;

// Unit normal facing the viewer's side of the surface (two-sided shading).
vec3 surface_normal() {
    vec3 n = normalize(v_normal);
    return gl_FrontFacing ? n : -n;
}

// Unit vector from the surface toward the eye.
vec3 view_dir() {
    return normalize(u_camera_pos - v_position);
}
