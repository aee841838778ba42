"""Independent checks of `sphere`: a Mitsuba/Dr.Jit reference renderer, image metrics, SDF checks against
manifold3d meshes, and metrics tracked over commits. See docs/reference.md."""
