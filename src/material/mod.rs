//! Materials: how light scatters at a surface (BSDFs), in a local shading frame.
