//! Run-time library paths for `ringside-full` (and the fuzz targets, which use this script), which the linked libraries do not set:
//! - libtorch (through ringside-policy's tch) lives in the project's .venv (LIBTORCH, set in
//!   .cargo/config.toml); `--no-as-needed` keeps libtorch_cuda linked so CUDA is found on a GPU machine
//!   (shared/reference/recipes.md);
//! - libmujoco (feature `mujoco`) lives in MUJOCO_DYNAMIC_LINK_DIR.

fn main() {
    println!("cargo::rerun-if-env-changed=LIBTORCH");
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}/lib");
        println!("cargo::rustc-link-arg=-Wl,--no-as-needed");
        println!("cargo::rustc-link-arg=-ltorch");
    }
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_some() {
        if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
}
