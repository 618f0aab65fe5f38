//! The extension links libtorch (through the reaction policy): an rpath to the project's .venv torch
//! (LIBTORCH, set in .cargo/config.toml) lets it load without `import torch` first; `ringside/__init__.py`
//! imports torch anyway, so a wheel installed elsewhere finds the torch beside it.

fn main() {
    println!("cargo::rerun-if-env-changed=LIBTORCH");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}/lib");
    }
}
