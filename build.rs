fn main() {
    ambient_build::emit_python_rpath();
    ambient_build::emit_libtorch_rpath();
}
