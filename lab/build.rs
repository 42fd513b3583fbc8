fn main() {
    // The benchmarks link libtorch (through ambient-nmp) and CPython (OMPL in-process);
    // the crate's tests and doctests need both on the rpath.
    ambient_build::emit_libtorch_rpath();
    ambient_build::emit_python_rpath();
}
