//! Pinned numerics: the same policy bits on every x86-64 CPU with AVX2 and FMA.
//!
//! libtorch picks its kernels by the CPU it runs on: ATen's vectorised kernels (reductions, softmax, layer
//! norm, SiLU, the normal sampler) come in a default, an AVX2 and an AVX-512 build, and MKL's GEMM picks a
//! code path, and cache blockings, by CPU family. Each choice sums in another order, and a bout is chaotic:
//! a difference in the last bit of one frame's prediction becomes a different bout within seconds. So before
//! libtorch first computes, [`pin`] fixes each choice to one that every such CPU can run the same way:
//! - `ATEN_CPU_CAPABILITY=avx2`: ATen's AVX2 kernels, plain IEEE arithmetic (no approximate reciprocals);
//! - MKL's conditional numerical reproducibility on its `COMPATIBLE` branch (`MKL_CBWR=COMPATIBLE`, then
//!   `mkl_cbwr_set`, read back): MKL documents only this branch as reproducible on Intel and non-Intel
//!   CPUs alike (its AVX2 branch falls back to the CPU's own dispatch on a non-Intel CPU);
//! - oneDNN off in ATen (`torch.backends.mkldnn.enabled = False`): its convolutions (the VQ-VAE's) choose
//!   their blockings, and so their sums' order, by the CPU's cache sizes; ATen's own kernels (im2col and the
//!   GEMM above, GELU) run instead. `ONEDNN_MAX_CPU_ISA=AVX2` caps whatever might still call it;
//! - the thread count, which the env and the CLI already fix (one libtorch thread unless asked otherwise).
//!
//! `RINGSIDE_NUMERICS=native` opts out (libtorch's own choices, faster on some CPUs; bouts then depend on the
//! CPU). Every process checks the pin with a canary, a few of the network's operations on fixed inputs
//! whose result bits are known ([`REFERENCE_CANARY`]): a pin that came too late (libtorch used before it, in
//! the same process) or a CPU that computes otherwise is reported, never silent.

use std::sync::OnceLock;

use ringside_motion::formats::digest::sha256_words;
use tch::{Kind, Tensor};

/// The environment variable that chooses the numerics: `pinned` (the default) or `native`.
pub const NUMERICS_VAR: &str = "RINGSIDE_NUMERICS";

/// The canary's SHA-256 under the pin, the same on every x86-64 CPU with AVX2 and FMA and this libtorch.
pub const REFERENCE_CANARY: &str = "422680f89396041d364f3ef79d417aacc3fd324f5c11e0d647771fbdfeb087ab";

/// The environment settings of the pin, read by libtorch (and by MKL and oneDNN) on first use.
pub const PINNED_SETTINGS: [(&str, &str); 3] =
    [("ATEN_CPU_CAPABILITY", "avx2"), ("MKL_CBWR", "COMPATIBLE"), ("ONEDNN_MAX_CPU_ISA", "AVX2")];

/// MKL's CNR branch codes (mkl_cbwr.h): the branch query, and the COMPATIBLE branch.
const MKL_CBWR_BRANCH: i32 = 1;
const MKL_CBWR_COMPATIBLE: i32 = 3;

extern "C" {
    // ATen's global context and its oneDNN switch (`torch.backends.mkldnn.enabled`), exported by libtorch_cpu
    // as C++ symbols: a member function takes its object first, so the C calling convention matches.
    #[link_name = "_ZN2at13globalContextEv"]
    fn at_global_context() -> *mut std::ffi::c_void;
    #[link_name = "_ZN2at7Context20setUserEnabledMkldnnEb"]
    fn at_context_set_user_enabled_mkldnn(context: *mut std::ffi::c_void, enabled: bool);
    #[link_name = "_ZNK2at7Context17userEnabledMkldnnEv"]
    fn at_context_user_enabled_mkldnn(context: *const std::ffi::c_void) -> bool;
    // MKL's service layer, statically linked into libtorch_cpu and exported by it (the `mkl_cbwr_*` names
    // are these with a wrapper that libtorch does not export).
    fn mkl_serv_cbwr_set(setting: i32) -> i32;
    fn mkl_serv_cbwr_get(option: i32) -> i32;
}

/// Which numerics this process runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The kernels fixed as the module documents: the same bits on every x86-64 CPU with AVX2 and FMA.
    Pinned,
    /// libtorch's own kernel choice (the `native` opt-out): faster on some CPUs, bouts depend on the CPU.
    Native,
}

impl Mode {
    /// The mode's name, as [`NUMERICS_VAR`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Pinned => "pinned",
            Mode::Native => "native",
        }
    }
}

/// What the pin did, and whether this process computes the reference bits.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Numerics {
    /// Which numerics the process runs.
    pub mode: Mode,
    /// The CPU has AVX2 and FMA, the condition of the reference bits.
    pub cpu_has_avx2_fma: bool,
    /// MKL's CNR branch as MKL reports it (3 = COMPATIBLE, 2 = AUTO, 0 = off).
    pub mkl_branch: i32,
    /// ATen may call oneDNN (off under the pin).
    pub onednn_enabled: bool,
    /// The canary's SHA-256 in this process.
    pub canary: String,
    /// The canary equals [`REFERENCE_CANARY`]: bouts here are the bits of every other pinned machine.
    pub reference: bool,
}

static STATE: OnceLock<Numerics> = OnceLock::new();

/// Reads [`NUMERICS_VAR`]: unset or `pinned` pins, `native` opts out; anything else is an error naming it.
pub fn requested_mode() -> Result<Mode, String> {
    match std::env::var(NUMERICS_VAR) {
        Err(std::env::VarError::NotPresent) => parse_mode(None),
        Ok(v) => parse_mode(Some(&v)),
        Err(e) => Err(format!("{NUMERICS_VAR}: {e}")),
    }
}

fn parse_mode(value: Option<&str>) -> Result<Mode, String> {
    match value {
        None | Some("") | Some("pinned") => Ok(Mode::Pinned),
        Some("native") => Ok(Mode::Native),
        Some(v) => Err(format!("{NUMERICS_VAR}={v:?}: expected `pinned` (the default) or `native`")),
    }
}

/// The entry points' check (CLI, Python module): [`requested_mode`]'s error, or [`pin`].
pub fn init() -> Result<&'static Numerics, String> {
    requested_mode()?;
    Ok(pin())
}

/// Pins libtorch's numerics once per process, before its first computation (idempotent; every model
/// constructor calls it). An unreadable [`NUMERICS_VAR`] pins, with a warning ([`init`] refuses it instead).
pub fn pin() -> &'static Numerics {
    STATE.get_or_init(|| {
        let mode = requested_mode().unwrap_or_else(|e| {
            eprintln!("warning: {e}; using pinned numerics");
            Mode::Pinned
        });
        let cpu_has_avx2_fma = cpu_has_avx2_fma();
        if mode == Mode::Pinned {
            // SAFETY (set_var): called before libtorch's threads start, from the first model constructor
            // or an entry point; libtorch reads these once, on first use.
            for (key, value) in PINNED_SETTINGS {
                std::env::set_var(key, value);
            }
            // SAFETY: plain C calls into MKL's service layer (a failure comes back as a code, read below) and
            // a setter on ATen's process-wide context, which lives for the whole process.
            unsafe {
                mkl_serv_cbwr_set(MKL_CBWR_COMPATIBLE);
                at_context_set_user_enabled_mkldnn(at_global_context(), false);
            }
        }
        // SAFETY: as above; the queries have no side effect.
        let (mkl_branch, onednn_enabled) =
            unsafe { (mkl_serv_cbwr_get(MKL_CBWR_BRANCH), at_context_user_enabled_mkldnn(at_global_context())) };
        let canary = canary_digest();
        let reference = canary == REFERENCE_CANARY;
        let state = Numerics { mode, cpu_has_avx2_fma, mkl_branch, onednn_enabled, canary, reference };
        if mode == Mode::Pinned && !reference {
            eprintln!("warning: {}", state.mismatch_reason());
        }
        state
    })
}

impl Numerics {
    /// Why a pinned process does not compute the reference bits, for the warning.
    fn mismatch_reason(&self) -> String {
        let why = if !self.cpu_has_avx2_fma {
            "this CPU lacks AVX2 or FMA, the condition of the reference numerics".to_string()
        } else if self.mkl_branch != MKL_CBWR_COMPATIBLE {
            format!("MKL runs {} instead of its COMPATIBLE branch (was libtorch used before ringside?)", mkl_branch_name(self.mkl_branch))
        } else {
            "libtorch computes other bits than the reference (was it used before ringside pinned it?)".to_string()
        };
        format!("pinned numerics: the canary is {}, the reference {REFERENCE_CANARY}: {why}; bouts will differ from other machines'", self.canary)
    }
}

/// A bench case timed again without the pin, in the same run: `exe bench WHICH` (`policy` or `train`) for
/// one preset, thread count, batch and step count, plus `extra` flags, in a child process with
/// `RINGSIDE_NUMERICS=native` and none of the pin's settings; returns its first JSON row's `key`. The pin's
/// settings are process-wide, so unpinned kernels need a process of their own.
pub fn time_unpinned(
    exe: &std::path::Path,
    which: &str,
    preset: &str,
    [threads, batch, steps]: [usize; 3],
    extra: &[&str],
    key: &str,
) -> Result<f64, String> {
    let (threads, batch, steps) = (threads.to_string(), batch.to_string(), steps.to_string());
    let mut args = vec!["bench", which, "--no-peer", "--no-unpinned", "--json", "--presets", preset];
    args.extend(["--threads", &threads, "--batch", &batch, "--steps", &steps]);
    args.extend(extra);
    let mut cmd = std::process::Command::new(exe);
    cmd.args(&args).env(NUMERICS_VAR, Mode::Native.name());
    for (name, _) in PINNED_SETTINGS {
        cmd.env_remove(name);
    }
    let out = cmd.output().map_err(|e| format!("{}: {e}", exe.display()))?;
    if !out.status.success() {
        return Err(format!("{} {}: {}", exe.display(), args.join(" "), String::from_utf8_lossy(&out.stderr)));
    }
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| format!("{}: {e}", exe.display()))?;
    rows[0][key].as_f64().ok_or_else(|| format!("{}: no {key} in its output", exe.display()))
}

/// MKL's name of a CNR branch code (mkl_cbwr.h).
pub fn mkl_branch_name(code: i32) -> String {
    match code {
        0 | 1 => "no CNR branch (its own dispatch)".to_string(),
        2 => "the AUTO branch".to_string(),
        3 => "the COMPATIBLE branch".to_string(),
        c => format!("CNR branch {c}"),
    }
}

fn cpu_has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Fixed inputs in [-1, 1), from an integer hash (no RNG state touched, libtorch's included).
fn fixed_values(n: usize, salt: u64) -> Vec<f32> {
    (0..n as u64)
        .map(|i| {
            let mut x = (i ^ salt.rotate_left(17)).wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(salt);
            x ^= x >> 31;
            x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x ^= x >> 29;
            ((x >> 40) as f32 / (1u64 << 23) as f32) - 1.0
        })
        .collect()
}

/// The SHA-256 of the result bits of the operations whose kernels the pin fixes, on fixed inputs: GEMM
/// (MKL), batched GEMM, row sums and a long sum, softmax, layer norm, SiLU, GELU, exp and tanh (ATen's
/// vectorised kernels and their SLEEF functions). Each tensor is under ATen's parallel grain, so libtorch's
/// thread count does not enter.
pub fn canary_digest() -> String {
    tch::no_grad(|| {
        let t = |n: usize, salt: u64, shape: &[i64]| Tensor::from_slice(&fixed_values(n, salt)).reshape(shape);
        let a = t(16 * 384, 1, &[16, 384]);
        let b = t(384 * 96, 2, &[384, 96]);
        let mm = a.matmul(&b);
        let bmm = t(4 * 16 * 64, 3, &[4, 16, 64]).bmm(&t(4 * 64 * 24, 4, &[4, 64, 24]));
        let long = t(8 * 2048, 5, &[8, 2048]);
        let w = t(96, 6, &[96]);
        let outputs = [
            mm.shallow_clone(),
            bmm,
            long.sum_dim_intlist(-1, false, Kind::Float),
            long.sum(Kind::Float).reshape([1]),
            mm.softmax(-1, Kind::Float),
            mm.layer_norm([96], Some(&w), Some(&w), 1e-5, false),
            mm.silu(),
            mm.gelu("none"),
            (mm.g_mul_scalar(0.05)).exp(),
            mm.tanh(),
        ];
        let mut words = Vec::new();
        for o in &outputs {
            words.extend(Vec::<f32>::try_from(o.contiguous().view([-1])).expect("canary tensors are float32"));
        }
        sha256_words(words.iter().map(|x| x.to_le_bytes()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mode_is_pinned_unless_native_is_asked_for_and_anything_else_is_refused_by_name() {
        assert_eq!(parse_mode(None), Ok(Mode::Pinned));
        assert_eq!(parse_mode(Some("pinned")), Ok(Mode::Pinned));
        assert_eq!(parse_mode(Some("native")), Ok(Mode::Native));
        let e = parse_mode(Some("fast")).unwrap_err();
        assert!(e.contains("RINGSIDE_NUMERICS") && e.contains("\"fast\""), "{e}");
    }

    #[test]
    fn the_fixed_inputs_are_spread_over_minus_one_to_one() {
        let v = fixed_values(10_000, 9);
        let (lo, hi) = v.iter().fold((f32::MAX, f32::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(lo >= -1.0 && hi < 1.0 && lo < -0.99 && hi > 0.99, "{lo} {hi}");
        assert_ne!(fixed_values(8, 1), fixed_values(8, 2));
    }
}
