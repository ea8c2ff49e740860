"""Environment light: spherical harmonics, irradiance, specular prefilter, light extraction."""
