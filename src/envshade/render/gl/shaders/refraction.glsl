// Dielectric interfaces. eta = n1 / n2 (the index on the incident side over the other);
// i unit, toward the surface; n unit, facing the incident side.
// Twins: envshade.shade.reflect.refract_or_reflect and fresnel_dielectric.

// Refraction that never returns GLSL's zero vector: under total internal reflection the
// ray is reflected.
vec3 refract_or_reflect(vec3 i, vec3 n, float eta) {
    vec3 t = refract(i, n, eta);
    return dot(t, t) > 0.0 ? t : reflect(i, n);
}

// Schlick's Fresnel with the cosine on the less dense side (the transmitted one when
// eta > 1), f0 = ((1 - eta) / (1 + eta))^2, and 1 under total internal reflection.
float fresnel_dielectric(vec3 i, vec3 n, float eta) {
    float c = -dot(n, i);
    float k = 1.0 - eta * eta * (1.0 - c * c);
    if (k < 0.0) return 1.0;
    float r = (1.0 - eta) / (1.0 + eta);
    return schlick(eta > 1.0 ? sqrt(k) : c, r * r);
}
