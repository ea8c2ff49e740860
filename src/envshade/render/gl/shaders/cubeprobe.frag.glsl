#version 330 core
// Cube-lookup probe: pixel (x, y) samples u_cube in the direction stored at texel (x, y) of
// u_dirs. With a cube whose texels encode (face, column, row) and NEAREST filtering this reads
// back the driver's face selection and texel addressing; with LINEAR filtering and
// GL_TEXTURE_CUBE_MAP_SEAMLESS it reads back seamless bilinear filtering.
uniform sampler2D u_dirs;
uniform samplerCube u_cube;
out vec4 frag_color;

void main() {
    vec3 d = texelFetch(u_dirs, ivec2(gl_FragCoord.xy), 0).xyz;
    frag_color = vec4(textureLod(u_cube, d, 0.0).rgb, 1.0);
}
