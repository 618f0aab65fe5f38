//! Run-time library paths for the `ringside` binary and its tests: mujoco-rs (feature `mujoco`) links
//! libmujoco without an rpath, so point one at MUJOCO_DYNAMIC_LINK_DIR (set in .cargo/config.toml).

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_some() {
        if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
}
