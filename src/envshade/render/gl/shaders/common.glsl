// Shared fragment inputs: world position and normal from mesh.vert.glsl, the eye position.
uniform vec3 u_camera_pos;

in vec3 v_position;
in vec3 v_normal;

// Unit normal facing the viewer's side of the surface (two-sided shading).
vec3 surface_normal() {
    vec3 n = normalize(v_normal);
    return gl_FrontFacing ? n : -n;
}

// The environment's frame: lookups turn world directions by u_env_rotation (R^T for a map
// turned by R, as convert --rotate) and scale the radiance by u_env_intensity. The renderer
// compiles its programs with ENV_IDENTITY defined while the environment is not turned (the
// common case), which saves llvmpipe a matrix product per pixel.
uniform mat3 u_env_rotation;
uniform float u_env_intensity;

vec3 env_dir(vec3 d) {
#ifdef ENV_IDENTITY
    return d;
#else
    return u_env_rotation * d;
#endif
}

// Unit vector from the surface toward the eye.
vec3 view_dir() {
    return normalize(u_camera_pos - v_position);
}
