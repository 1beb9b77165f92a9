//! Build script of alfd-learners: enables the AVX-512 DTW kernel
//! (`cfg(alfd_avx512)`) when the compiler is Rust 1.89 or newer, the first
//! release with a stable `avx512f` target feature. Older compilers (the
//! workspace supports 1.85) build the AVX2 and baseline kernels only.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(alfd_avx512)");
    println!("cargo::rerun-if-env-changed=RUSTC");
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let Ok(out) = std::process::Command::new(rustc).arg("--version").output() else {
        return;
    };
    // "rustc 1.95.0 (59807616e 2026-04-14)"
    let text = String::from_utf8_lossy(&out.stdout);
    let minor = text.split_whitespace().nth(1).and_then(|v| v.split('.').nth(1)).and_then(|m| m.parse::<u32>().ok());
    if minor.is_some_and(|m| m >= 89) {
        println!("cargo::rustc-cfg=alfd_avx512");
    }
}
