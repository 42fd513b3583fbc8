fn main() {
    // The harness links libtorch (through ambient-nmp) and CPython (through the
    // planners' bridges); the crate's tests and doctests need both on the rpath.
    ambient_build::emit_libtorch_rpath();
    ambient_build::emit_python_rpath();
}
