//! Link fix for tch on libtorch from the PyTorch wheel (see shared/reference/recipes.md):
//! the binaries get no rpath, and `--as-needed` drops libtorch_cuda so CUDA is silently unavailable.
//! torch-sys exports the libtorch library directory as DEP_TCH_LIBTORCH_LIB.
fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        // Applies to every binary, test and example of this crate. Dependents (the CLI) need the same
        // lines in their own build script or `cargo:rustc-link-arg` there.
        println!("cargo:rustc-link-arg=-Wl,-rpath={dir}");
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
        println!("cargo:rustc-link-arg=-ltorch");
        println!("cargo:rustc-env=RINGSIDE_LIBTORCH_LIB={dir}");
    }
}
