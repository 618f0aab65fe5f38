//! The extension links libtorch (through the reaction policy). Two run-time paths: the torch installed
//! beside the package (`site-packages/torch/lib`, what an installed wheel has), then the project's .venv torch
//! it was built against (LIBTORCH, set in .cargo/config.toml). `ringside/__init__.py` imports torch first
//! anyway, so the libraries are already loaded where a torch is importable.

fn main() {
    println!("cargo::rerun-if-env-changed=LIBTORCH");
    println!("cargo::rustc-link-arg=-Wl,-rpath,$ORIGIN/../torch/lib");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}/lib");
    }
}
