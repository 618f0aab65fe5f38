//! Where a policy's punches lose their speed. On the held-out parts of bouts, the hands' closing speed on
//! the opponent's head (`metrics::fast_punches` counts its peaks) of four motions: the data; the online
//! decoder given the data's own next latent, one step at a time from the data's history; one sampled step
//! from the data's history; the reactive run (the policy on its own history, the opponent replayed); and that
//! run with each new history latent re-encoded from the frames it produced instead of the sampled latent.
//! Printed as JSON: per motion, the share of frame steps with a hand closing faster than
//! `FAST_PUNCH_SPEED_MPS` and the 99th percentile of the closing speed (m/s); and the same of the hands'
//! speed relative to the fighter's own hips for the data and the reactive run (`arm_speed_*`), which does
//! not depend on where the opponent is.
//! `cargo run -p ringside-policy --release --example decode_speed -- MODEL_DIR DATA [MAX_SEQUENCES]`.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use ringside_motion::metrics::{closing_speeds, FAST_PUNCH_SPEED_MPS};
use ringside_motion::pose::joint_positions;
use ringside_motion::skeleton::{HANDS, HIPS};
use ringside_motion::Pose;
use ringside_policy::data::Dataset;
use ringside_policy::{LatentChoice, Policy, Query};
use serde_json::json;

#[derive(Parser)]
#[command(name = "decode_speed", about = "Hand closing speeds of the data, the decoder on the data's latents, one sampled step and the reactive run")]
struct Args {
    /// The model's directory.
    model: PathBuf,
    /// A folder of bouts (`ringside synth`); their held-out parts are used.
    data: PathBuf,
    /// At most this many held-out sequences.
    #[arg(default_value_t = 8)]
    max_sequences: usize,
}

/// Closing speeds (m/s) of both hands of `a` on the head of `o` over consecutive frame pairs.
fn closing(a: &[Pose], o: &[Pose], fps: f64, out: &mut Vec<f64>) {
    let (a, o) = (joint_positions(a), joint_positions(o));
    for h in HANDS {
        out.extend(closing_speeds(&a, &o, h, fps));
    }
}

/// Speeds (m/s) of both hands of `a` relative to its own hips over consecutive frame pairs: how fast the
/// arms move, wherever the opponent is.
fn arm_speed(a: &[Pose], fps: f64, out: &mut Vec<f64>) {
    for t in 1..a.len() {
        for h in HANDS {
            let rel = |k: usize| a[k].positions[h] - a[k].positions[HIPS];
            out.push((rel(t) - rel(t - 1)).length() * fps);
        }
    }
}

fn summary(mut v: Vec<f64>) -> serde_json::Value {
    let fast = v.iter().filter(|&&s| s > FAST_PUNCH_SPEED_MPS).count() as f64 / v.len().max(1) as f64;
    v.sort_by(f64::total_cmp);
    let p99 = v.get(((v.len() as f64 * 0.99) as usize).min(v.len().saturating_sub(1))).copied().unwrap_or(f64::NAN);
    json!({ "fast_share_pct": 100.0 * fast, "p99_mps": p99, "steps": v.len() })
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("decode_speed: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(a: Args) -> Result<(), String> {
    ringside_policy::set_threads(1);
    // The sampled steps draw from libtorch's generator: seeded, so a rerun on the same machine repeats them.
    tch::manual_seed(0);
    let p = Policy::load(&a.model, tch::Device::Cpu).map_err(|e| format!("model: {e}"))?;
    let fps = p.cfg.train.fps;
    let ds = Dataset::load(&a.data, fps).map_err(|e| format!("data: {e}"))?;
    let (mut data, mut given, mut sampled, mut reactive) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut arms_data, mut arms_reactive) = (Vec::new(), Vec::new());
    let mut reencoded = Vec::new();
    for (_, agent, opp) in ds.test_poses.iter().take(a.max_sequences) {
        let n = agent.len().min(opp.len());
        closing(&agent[..n], &opp[..n], fps, &mut data);
        arm_speed(&agent[..n], fps, &mut arms_data);
        let (mut own, mut other) = p.start(&agent[..4], &opp[..4]).map_err(|e| e.to_string())?;
        let mut ts = 4;
        while ts + 4 <= n {
            // The data's next latent: the VQ code of the next 4 recorded frames.
            let mut ahead = own.clone();
            for pose in &agent[ts..ts + 4] {
                ahead.push_observed(*pose);
            }
            let z = p.encode_latent(&ahead);
            let queries = [Query { latent: LatentChoice::Given(&z), ..Query::new(&own, &other) }, Query::new(&own, &other)];
            let preds = p.predict(&queries).map_err(|e| e.to_string())?;
            for (pred, out) in preds.iter().zip([&mut given, &mut sampled]) {
                let mut h = own.clone();
                let mut chunk = vec![agent[ts - 1]];
                chunk.extend(pred.features.iter().map(|f| h.push_predicted(f)));
                closing(&chunk, &opp[ts - 1..ts + 4], fps, out);
            }
            for k in 0..4 {
                own.push_observed(agent[ts + k]);
                other.push_observed(opp[ts + k]);
            }
            own.push_latent(z);
            ts += 4;
        }
        // The reactive run with each new latent re-encoded from the frames it produced (the VQ code of
        // what was shown) instead of the sampled latent.
        let (mut own, mut other) = p.start(&agent[..4], &opp[..4]).map_err(|e| e.to_string())?;
        let mut shown: Vec<Pose> = agent[..4].to_vec();
        let mut ts = 4;
        while ts + 4 <= n {
            let pred = p.predict(&[Query::new(&own, &other)]).map_err(|e| e.to_string())?.pop().unwrap();
            for (k, f) in pred.features.iter().enumerate() {
                shown.push(own.push_predicted(f));
                other.push_observed(opp[ts + k]);
            }
            let z = p.encode_latent(&own);
            own.push_latent(z);
            ts += 4;
        }
        closing(&shown, &opp[..shown.len()], fps, &mut reencoded);
        let r = p.reactive(&agent[..n], &opp[..n]).map_err(|e| e.to_string())?;
        closing(&r, &opp[..r.len()], fps, &mut reactive);
        arm_speed(&r, fps, &mut arms_reactive);
    }
    let out = json!({
        "model": a.model.display().to_string(), "fast_speed_mps": FAST_PUNCH_SPEED_MPS,
        "data": summary(data), "decoder_on_data_latent": summary(given), "one_sampled_step": summary(sampled),
        "reactive_run": summary(reactive), "reactive_run_reencoded": summary(reencoded),
        "arm_speed_data": summary(arms_data), "arm_speed_reactive_run": summary(arms_reactive),
    });
    println!("{}", serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?);
    Ok(())
}
