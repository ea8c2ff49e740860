"""NumPy reference shading: the CPU twin of every GLSL formula."""
