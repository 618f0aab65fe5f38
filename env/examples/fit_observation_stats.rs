//! Fits the observation statistics bundled in `assets/observation_stats.json` (see
//! `ringside_env::observation`): the raw observations of both fighters over scripted-vs-scripted bouts (the
//! motion an agent should learn to make) and over bouts of a body-mode agent acting uniformly at random
//! against the scripted boxer (the motion a fresh agent makes), every frame.
//!
//! `cargo run --release -p ringside-env --example fit_observation_stats [-- OUT.json]`

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_env::observation::ObservationStats;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig, OBS_DIM};
use ringside_motion::formats::atomic_write::write_file_atomically;

const BOUTS_PER_SET: u64 = 8;
const FRAMES: usize = 1800;

fn main() -> anyhow::Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "assets/observation_stats.json".into());
    let mut rows: Vec<Vec<f32>> = Vec::new();
    let sets = [
        ([ControllerKind::Scripted, ControllerKind::Scripted], "scripted vs scripted"),
        ([ControllerKind::External, ControllerKind::Scripted], "uniform random body actions vs scripted"),
    ];
    for (controllers, _) in sets {
        let config = EnvConfig {
            controllers,
            action_mode: ActionMode::Body,
            frames_per_step: 1,
            max_frames: FRAMES,
            normalize_observations: false,
            ..EnvConfig::default()
        };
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
        "{} bouts each of {} (seeds 1000-{}, up to {FRAMES} frames, physics resolve), both fighters, {} observations",
        BOUTS_PER_SET,
        sets.map(|s| s.1).join(" and "),
        1000 + BOUTS_PER_SET - 1,
        rows.len()
    );
    let stats = ObservationStats::fit(rows.iter().map(|r| &r[..OBS_DIM]), fitted_on);
    let mut json = serde_json::to_string_pretty(&stats)?;
    json.push('\n');
    write_file_atomically(std::path::Path::new(&out), json.as_bytes())?;
    println!("{}: {}", out, stats.fitted_on);
    Ok(())
}
