fn main() {
    // The module links libpython (the venv's base interpreter, which loads it as a
    // shared library too) and libtorch from the venv's torch wheel: rpaths to both, so
    // `import ambient` needs no LD_LIBRARY_PATH.
    ambient_build::emit_python_rpath();
    ambient_build::emit_libtorch_rpath();
}
