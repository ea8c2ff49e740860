// Schlick's Fresnel approximation (Schlick 1994); twin: envshade.shade.reflect.schlick.
float schlick(float cos_theta, float f0) {
    float m = 1.0 - clamp(cos_theta, 0.0, 1.0);
    float m2 = m * m;
    return f0 + (1.0 - f0) * m2 * m2 * m;
}

float f0_from_ior(float ior) {
    float r = (ior - 1.0) / (ior + 1.0);
    return r * r;
}
