//! Fits the observation statistics bundled in `assets/observation_stats.json` (see
//! `ringside_env::observation`): the raw observations of both fighters over scripted-vs-scripted bouts (the
//! motion an agent should learn to make) and over bouts of a body-mode agent acting uniformly at random
//! against the scripted boxer (the motion a fresh agent makes), every frame. With `--dynamic`, the same
//! bouts in physics dynamic (default assist), into `assets/observation_stats_dynamic.json`: the whole
//! observation of a simulated body, its body block included (`ringside_env::body_observation`).
//!
//! `cargo run --release -p ringside-env --example fit_observation_stats [-- [--dynamic] [OUT.json]]`

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_env::observation::ObservationStats;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig};
use ringside_physics::correction::Mode;
use ringside_motion::formats::atomic_write::write_file_atomically;

const BOUTS_PER_SET: u64 = 8;
const FRAMES: usize = 1800;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dynamic = args.iter().any(|a| a == "--dynamic");
    let default_out = if dynamic { "assets/observation_stats_dynamic.json" } else { "assets/observation_stats.json" };
    let out = args.iter().find(|a| !a.starts_with("--")).cloned().unwrap_or_else(|| default_out.into());
    let mut rows: Vec<Vec<f32>> = Vec::new();
    let sets = [
        ([ControllerKind::Scripted, ControllerKind::Scripted], "scripted vs scripted"),
        ([ControllerKind::External, ControllerKind::Scripted], "uniform random body actions vs scripted"),
    ];
    for (controllers, _) in sets {
        let mut config = EnvConfig {
            controllers,
            action_mode: ActionMode::Body,
            frames_per_step: 1,
            max_frames: FRAMES,
            normalize_observations: false,
            ..EnvConfig::default()
        };
        if dynamic {
            config.physics.mode = Mode::Dynamic;
        }
        let mut env = Env::new(config)?;
        let mut rng = Pcg64Mcg::seed_from_u64(12);
        for seed in 0..BOUTS_PER_SET {
            let (obs, _) = env.reset(1000 + seed)?;
            rows.extend(obs);
            loop {
                let action: Vec<f32> = (0..env.action_dim()).map(|_| rng.random_range(-1.0..1.0)).collect();
                let acts = [0, 1].map(|i| (controllers[i] == ControllerKind::External).then_some(action.as_slice()));
                let s = env.step(acts)?;
                rows.extend(s.obs);
                if s.terminated || s.truncated {
                    break;
                }
            }
        }
    }
    let fitted_on = format!(
        "{} bouts each of {} (seeds 1000-{}, up to {FRAMES} frames, physics {}), both fighters, {} observations",
        BOUTS_PER_SET,
        sets.map(|s| s.1).join(" and "),
        1000 + BOUTS_PER_SET - 1,
        if dynamic { "dynamic, default assist" } else { "resolve" },
        rows.len()
    );
    let dim = rows.first().map_or(0, Vec::len);
    let stats = ObservationStats::fit(rows.iter().map(|r| &r[..dim]), dim, fitted_on);
    let mut json = serde_json::to_string_pretty(&stats)?;
    json.push('\n');
    write_file_atomically(std::path::Path::new(&out), json.as_bytes())?;
    println!("{}: {}", out, stats.fitted_on);
    Ok(())
}
