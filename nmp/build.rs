fn main() {
    ambient_build::emit_libtorch_rpath();
    ambient_build::emit_torch_version();
}
