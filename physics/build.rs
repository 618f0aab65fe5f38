//! With the `mujoco` feature, the test and example binaries of this crate find libmujoco at run time
//! through an rpath to MUJOCO_DYNAMIC_LINK_DIR (mujoco-rs links it but sets no rpath).

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_some() {
        if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
}
