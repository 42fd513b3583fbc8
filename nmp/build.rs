fn main() {
    ambient_build::emit_libtorch_rpath();
}
