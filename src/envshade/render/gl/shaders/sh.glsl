// The 9 real SH basis functions (order 1, y, z, x, xy, yz, 3z^2-1, xz, x^2-y^2);
// twin: envshade.shade.lambert.sh9_basis.
vec3 sh9_eval(vec3 c[9], vec3 d) {
    vec3 r = c[0] * 0.28209479177387814;
    r += c[1] * (0.4886025119029199 * d.y);
    r += c[2] * (0.4886025119029199 * d.z);
    r += c[3] * (0.4886025119029199 * d.x);
    r += c[4] * (1.0925484305920792 * d.x * d.y);
    r += c[5] * (1.0925484305920792 * d.y * d.z);
    r += c[6] * (0.31539156525252005 * (3.0 * d.z * d.z - 1.0));
    r += c[7] * (1.0925484305920792 * d.x * d.z);
    r += c[8] * (0.5462742152960396 * (d.x * d.x - d.y * d.y));
    return r;
}
