fn main() {
    ambient_build::emit_python_rpath();
}
