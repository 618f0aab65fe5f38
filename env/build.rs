//! This crate's test and example binaries link libtorch (through the reaction policy): an rpath to the
//! project's .venv torch (LIBTORCH, set in .cargo/config.toml), as tch sets none.

fn main() {
    println!("cargo::rerun-if-env-changed=LIBTORCH");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}/lib");
    }
}
