//! Golden files: the bits of a policy bout, a policy vs scripted bout and a tiny model's training, made
//! once on one machine (`tests/golden/*.json`) and checked on every other. With the pinned numerics
//! (`ringside_policy::numerics`) every x86-64 CPU with AVX2 and FMA must reproduce them exactly; a change
//! that moves a bit fails here, on any machine.
//!
//! A change that is meant to change the bouts (a new default model, new physics) re-makes the fixtures:
//! `RINGSIDE_BLESS_GOLDEN=1 cargo test --release --test golden`, then commit them with the reason.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::digest::sha256_words;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Runs the CLI with `env` added to (and RINGSIDE_NUMERICS removed from, unless `env` sets it) the
/// environment: a developer's own setting must not decide the test.
fn ringside(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ringside"));
    c.args(args);
    for k in ["RINGSIDE_NUMERICS", "ATEN_CPU_CAPABILITY", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA", "MKL_ENABLE_INSTRUCTIONS"] {
        c.env_remove(k);
    }
    c.envs(env.iter().copied());
    let o = c.output().expect("the CLI runs");
    assert!(o.status.success(), "ringside {args:?} with {env:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// A golden case: the command that makes it, and the digests it gives.
struct Case {
    name: &'static str,
    command: String,
    digests: BTreeMap<String, String>,
}

/// The bout `args` make, as the digests of its arrays.
fn bout_case(name: &'static str, args: &[&str], env: &[(&str, &str)], dir: &Path) -> Case {
    let out = dir.join(format!("{name}.npz"));
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["--out", out.to_str().unwrap(), "--json"]);
    let o = ringside(&full, env);
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bout = Bout::read(&out).unwrap();
    let digests = bout.digests();
    assert_eq!(summary["positions_sha256"].as_str(), Some(digests["positions"].as_str()), "the summary prints the file's digest");
    Case { name, command: format!("ringside {}", args.join(" ")), digests }
}

/// A tiny model trained 20 steps (VQ-VAE, then stage 2 on it) with `threads` libtorch threads, on two
/// synthetic sparring bouts: the digests of the weights' tensors.
fn training_case(name: &'static str, threads: &str, env: &[(&str, &str)], dir: &Path) -> Case {
    let data = dir.join("sparring");
    if !data.is_dir() {
        ringside(&["synth", "--bouts", "2", "--seconds", "8", "--seed", "0", "--out", data.to_str().unwrap()], &[]);
    }
    let model = dir.join(name);
    let _ = std::fs::remove_dir_all(&model);
    let (d, m) = (data.to_str().unwrap(), model.to_str().unwrap());
    for stage in ["vqvae", "policy"] {
        ringside(&["train", stage, "--data", d, "--preset", "tiny", "--steps", "20", "--threads", threads, "--out", m, "--json"], env);
    }
    let mut digests = BTreeMap::new();
    for file in ["vqvae.safetensors", "policy.safetensors"] {
        for (tensor, digest) in safetensors_digests(&model.join(file)) {
            digests.insert(format!("{file}:{tensor}"), digest);
        }
    }
    let command = format!(
        "ringside synth --bouts 2 --seconds 8 --seed 0 --out D; ringside train vqvae|policy --data D --preset tiny --steps 20 --threads {threads} --out M"
    );
    Case { name, command, digests }
}

/// The SHA-256 of each float32 tensor's bytes in a safetensors file (its JSON header names them and
/// their byte ranges), by tensor name.
fn safetensors_digests(path: &Path) -> BTreeMap<String, String> {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let data = &bytes[8 + n..];
    let mut out = BTreeMap::new();
    for (name, t) in header.as_object().unwrap() {
        if name == "__metadata__" {
            continue;
        }
        assert_eq!(t["dtype"], "F32", "{}: {name}", path.display());
        let range = &t["data_offsets"];
        let (a, b) = (range[0].as_u64().unwrap() as usize, range[1].as_u64().unwrap() as usize);
        out.insert(name.clone(), sha256_words(data[a..b].chunks_exact(4).map(|c| c.try_into().unwrap())));
    }
    assert!(!out.is_empty(), "{}: no tensors", path.display());
    out
}

/// All golden cases, run with `env` added.
fn cases(env: &[(&str, &str)], dir: &Path) -> Vec<Case> {
    vec![
        bout_case("bout_policy_vs_policy", &["bout", "--seed", "3", "--frames", "300"], env, dir),
        bout_case("bout_policy_vs_scripted", &["bout", "--red", "policy", "--blue", "scripted", "--seed", "0", "--frames", "300"], env, dir),
        // Simulated bodies (Rapier's solver, no libtorch): the same bytes on every machine too.
        bout_case("bout_scripted_dynamic", &["bout", "--red", "scripted", "--blue", "scripted", "--physics", "dynamic", "--seed", "2", "--frames", "300"], env, dir),
        training_case("training_tiny_1_thread", "1", env, dir),
        training_case("training_tiny_2_threads", "2", env, dir),
    ]
}

fn fixture(name: &str) -> serde_json::Value {
    let path = golden_dir().join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (make it: RINGSIDE_BLESS_GOLDEN=1)", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The keys whose digest differs from the fixture's, or that only one side has.
fn differences(case: &Case) -> Vec<String> {
    let want = fixture(case.name);
    let want: BTreeMap<String, String> = serde_json::from_value(want["sha256"].clone()).unwrap();
    let keys: std::collections::BTreeSet<&String> = want.keys().chain(case.digests.keys()).collect();
    keys.into_iter().filter(|k| want.get(*k) != case.digests.get(*k)).cloned().collect()
}

fn bless(case: &Case) {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string()))
        .unwrap_or_default();
    let v = serde_json::json!({
        "command": case.command,
        "made_on": cpu,
        "numerics": "pinned",
        "sha256": case.digests,
    });
    std::fs::create_dir_all(golden_dir()).unwrap();
    std::fs::write(golden_dir().join(format!("{}.json", case.name)), serde_json::to_string_pretty(&v).unwrap() + "\n").unwrap();
}

#[test]
fn bouts_and_training_reproduce_the_golden_files_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let blessing = std::env::var_os("RINGSIDE_BLESS_GOLDEN").is_some();
    let mut failed = Vec::new();
    for case in cases(&[], dir.path()) {
        if blessing {
            bless(&case);
            continue;
        }
        let diff = differences(&case);
        if !diff.is_empty() {
            failed.push(format!("{} ({}): {} of {} digests differ, first {:?}", case.name, case.command, diff.len(), case.digests.len(), &diff[..diff.len().min(4)]));
        }
    }
    assert!(failed.is_empty(), "golden files not reproduced (`ringside numerics` tells whether this machine computes the reference bits):\n{}", failed.join("\n"));
}

/// The kernel choices a user (or another CPU) could force on libtorch, as far as this machine can run them.
fn forced_settings() -> Vec<Vec<(&'static str, &'static str)>> {
    let mut s = vec![
        vec![("ATEN_CPU_CAPABILITY", "default")],
        vec![("ATEN_CPU_CAPABILITY", "avx2")],
        vec![("MKL_CBWR", "AUTO")],
        vec![("MKL_CBWR", "AVX2")],
        vec![("MKL_CBWR", "AVX2,STRICT")],
        vec![("MKL_ENABLE_INSTRUCTIONS", "SSE4_2")],
        vec![("ONEDNN_MAX_CPU_ISA", "SSE41")],
    ];
    if std::arch::is_x86_feature_detected!("avx512f") {
        s.push(vec![("ATEN_CPU_CAPABILITY", "avx512")]);
        s.push(vec![("MKL_CBWR", "AVX512")]);
        s.push(vec![("ONEDNN_MAX_CPU_ISA", "AVX512_CORE")]);
    }
    s
}

#[test]
fn the_pin_overrides_every_forced_kernel_choice_and_without_it_they_change_the_bits() {
    let dir = tempfile::tempdir().unwrap();
    if std::env::var_os("RINGSIDE_BLESS_GOLDEN").is_some() {
        return;
    }
    let mut failed = Vec::new();
    let pvp = ["bout", "--seed", "3", "--frames", "300"];
    let mut unpinned = std::collections::BTreeSet::new();
    for setting in forced_settings() {
        // Pinned (the default): the forced choice is overridden, every golden file holds.
        let n: serde_json::Value = serde_json::from_slice(&ringside(&["numerics", "--json"], &setting).stdout).unwrap();
        if n["reference"] != true {
            failed.push(format!("{setting:?}: `ringside numerics` says {n}"));
        }
        for case in cases(&setting, dir.path()) {
            let diff = differences(&case);
            if !diff.is_empty() {
                failed.push(format!("{setting:?}: {} differs in {} digests", case.name, diff.len()));
            }
        }
        // Opted out, the same forced choice decides the bout's bits.
        let mut native = setting.clone();
        native.push(("RINGSIDE_NUMERICS", "native"));
        unpinned.insert(bout_case("bout_policy_vs_policy", &pvp, &native, dir.path()).digests["positions"].clone());
    }
    assert!(failed.is_empty(), "the pin did not hold:\n{}", failed.join("\n"));
    // The forced choices do reach libtorch (so the pinned runs above agree because of the pin, not because
    // the variables went unread): without the pin they do not all give one bout. (How many differ depends on
    // the CPU: a forced choice that is the CPU's own, avx2 on a CPU without AVX-512, changes nothing.)
    assert!(unpinned.len() >= 2, "unpinned, the forced settings gave only {} different bouts", unpinned.len());
}
