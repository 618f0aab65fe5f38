//! Run-time library path of libmujoco (feature `mujoco`, the cross-check), which lives in
//! MUJOCO_DYNAMIC_LINK_DIR (.cargo/config.toml) and sets none itself. This package links no libtorch: the
//! commands that do are in cli-full/.

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_some() {
        if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
}
