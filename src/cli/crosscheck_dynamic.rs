//! `ringside crosscheck --dynamic`: the dynamic mode's bodies in Rapier against the same bodies in MuJoCo,
//! on the same targets (`ringside_physics::dynamic::engines`).

use anyhow::{ensure, Result};

use super::crosscheck::Args;

/// Distances of the jab tests, metres: the glove reaches 3 to 12 cm into the defender's head target.
#[cfg(feature = "mujoco")]
const JAB_DISTANCES_M: [f64; 4] = [0.52, 0.55, 0.58, 0.61];
/// Jabs per distance.
#[cfg(feature = "mujoco")]
const JABS: usize = 5;

/// Runs `ringside crosscheck --dynamic`.
#[cfg(feature = "mujoco")]
pub fn run(args: &Args) -> Result<()> {
    use ringside_motion::skeleton::JOINT_NAMES;
    use ringside_physics::bench::looped_capture_bout;
    use ringside_physics::dynamic::engines::{engine_agreement, EngineAgreement};
    use ringside_physics::dynamic::DynamicParams;
    use ringside_physics::PhysicsConfig;
    use serde_json::json;

    use crate::input::asset;
    use crate::progress::bar;

    ensure!(args.count >= 1 && args.count <= 100, "--count {} must be in 1..=100", args.count);
    ensure!(args.frames >= 2 && args.frames <= 108_000, "--frames {} must be in 2..=108000", args.frames);
    if let Some(d) = args.distance {
        ensure!(d.is_finite() && (0.2..=20.0).contains(&d), "--distance {d} must be in [0.2, 20] metres");
    }
    ensure!(args.bouts.is_empty(), "--dynamic runs the bundled capture's bouts; it takes no BOUT files");
    let path = asset(ringside_motion::assets::CAPTURE)?;
    let mut total = EngineAgreement::default();
    let mut rows = Vec::new();
    let progress = bar((args.count + JAB_DISTANCES_M.len()) as u64, "bouts");
    let mut jabs = EngineAgreement::default();
    let mut jab_rows = Vec::new();
    for k in 0..args.count {
        // The contact cross-check's spread of shifts and ranges.
        let shift = 3.0 * (k % 10) as f64 + 1.0 + 0.5 * (k / 10) as f64;
        let distance = args.distance.unwrap_or(0.55 + 0.05 * (k % 10) as f64);
        let bout = looped_capture_bout(&path, 30.0, shift, distance, args.frames)?;
        let a = engine_agreement(bout.models.clone(), &bout.frames, bout.fps, PhysicsConfig::default())?;
        rows.push((format!("capture vs mirror, shift {shift} s, {distance:.2} m"), a.clone()));
        total.merge(&a);
        progress.inc(1);
    }
    // Jabs at a standing defender: one clean glove-to-head contact each, the same punch in both engines.
    let skel = ringside_physics::synthetic::test_skeleton();
    let body = std::sync::Arc::new(ringside_physics::BodyModel::new(&skel));
    for k in 0..JAB_DISTANCES_M.len() {
        let d = JAB_DISTANCES_M[k];
        let frames = ringside_physics::synthetic::jab_bout(&skel, d, JABS);
        // The jab's target reaches into the head (no correction first): the bodies, not the correction,
        // stop the glove.
        let config = PhysicsConfig { dynamic: DynamicParams { resolve_targets: false, ..DynamicParams::default() }, ..PhysicsConfig::default() };
        let a = engine_agreement([body.clone(), body.clone()], &frames, 30.0, config)?;
        jab_rows.push((format!("{JABS} jabs at a standing head, {d:.2} m"), a.clone()));
        jabs.merge(&a);
        progress.inc(1);
    }
    progress.finish_and_clear();
    let row_json = |name: &str, a: &EngineAgreement| {
        json!({"bout": name, "frames": a.frames, "mean_joint_difference_m": a.mean_difference_m(),
            "worst_frame_difference_m": a.worst_frame_difference_m, "tracking_error_m": {"rapier": a.tracking_error_m()[0], "mujoco": a.tracking_error_m()[1]},
            "assist_bw": {"rapier": a.assist_bw()[0], "mujoco": a.assist_bw()[1]},
            "fallen_frames": {"rapier": a.fallen_frames[0], "mujoco": a.fallen_frames[1]},
            "hits": {"rapier": a.hits[0], "mujoco": a.hits[1]},
            "hit_impulse_total_ns": {"rapier": EngineAgreement::total_impulse_ns(&a.impulses)[0], "mujoco": EngineAgreement::total_impulse_ns(&a.impulses)[1]},
            "hits_with_impulse_within_20_percent": EngineAgreement::share_within(&a.impulses, 0.2),
            "hits_scored_by_both": a.same_hits.len(),
            "same_hits_impulse_total_ns": {"rapier": EngineAgreement::total_impulse_ns(&a.same_hits)[0], "mujoco": EngineAgreement::total_impulse_ns(&a.same_hits)[1]},
            "same_hits_within_20_percent": EngineAgreement::share_within(&a.same_hits, 0.2)})
    };
    if args.json {
        let mut pooled = row_json("all", &total);
        pooled["joint_difference_m"] = json!(JOINT_NAMES.iter().zip(total.joint_difference_m()).map(|(n, d)| (n.to_string(), d)).collect::<Vec<_>>());
        pooled["impulses"] = json!(total.impulses);
        pooled["same_hits"] = json!(total.same_hits);
        let mut jab_pooled = row_json("all jabs", &jabs);
        jab_pooled["same_hits"] = json!(jabs.same_hits);
        let out = json!({"bouts": rows.iter().map(|(n, a)| row_json(n, a)).collect::<Vec<_>>(), "all": pooled,
            "jabs": jab_rows.iter().map(|(n, a)| row_json(n, a)).collect::<Vec<_>>(), "all_jabs": jab_pooled});
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let line = |name: &str, a: &EngineAgreement| {
        let [tr, tm] = a.tracking_error_m();
        let [ir, im] = EngineAgreement::total_impulse_ns(&a.impulses);
        println!(
            "{name:<40} {:>5} frames  Δjoint mean {:5.1} mm (worst frame {:5.1})  tracking R {:4.1} / M {:4.1} mm  hits R {:>3} / M {:>3}  impulse R {:6.2} / M {:6.2} N s, {:3.0} % of hits within 20 %",
            a.frames,
            1e3 * a.mean_difference_m(),
            1e3 * a.worst_frame_difference_m,
            1e3 * tr,
            1e3 * tm,
            a.hits[0],
            a.hits[1],
            ir,
            im,
            100.0 * EngineAgreement::share_within(&a.impulses, 0.2)
        );
    };
    for (name, a) in &rows {
        line(name, a);
    }
    line("all", &total);
    let [ar, am] = total.assist_bw();
    println!("residual force: Rapier {ar:.3}, MuJoCo {am:.3} body weights on average; frames down: Rapier {}, MuJoCo {}", total.fallen_frames[0], total.fallen_frames[1]);
    let per_joint: Vec<String> = JOINT_NAMES.iter().zip(total.joint_difference_m()).map(|(n, d)| format!("{n} {:.1}", 1e3 * d)).collect();
    println!("per joint, mean |Rapier − MuJoCo| (mm): {}", per_joint.join(", "));
    let impulses = |what: &str, hits: &[ringside_physics::dynamic::engines::HitImpulses]| {
        let mut rel: Vec<f64> = hits.iter().filter(|h| h.rapier_ns > 0.0).map(|h| h.relative_difference()).collect();
        if rel.is_empty() {
            println!("hit impulses, {what}: none");
            return;
        }
        rel.sort_by(f64::total_cmp);
        let [r, m] = EngineAgreement::total_impulse_ns(hits);
        println!(
            "hit impulses, {what}: {} hits, Rapier {r:.1} N s, MuJoCo {m:.1} N s in all; |MuJoCo − Rapier| / Rapier median {:.0} %, within 20 % for {:.0} % of them",
            rel.len(),
            100.0 * rel[rel.len() / 2],
            100.0 * EngineAgreement::share_within(hits, 0.2)
        );
    };
    impulses("every Rapier hit, over its window", &total.impulses);
    impulses("the hits both engines scored, each its own", &total.same_hits);
    println!();
    for (name, a) in &jab_rows {
        line(name, a);
    }
    line("all jabs", &jabs);
    impulses("jabs, every Rapier hit, over its window", &jabs.impulses);
    impulses("jabs both engines scored, each its own", &jabs.same_hits);
    Ok(())
}

/// Runs `ringside crosscheck --dynamic`: this build has no MuJoCo.
#[cfg(not(feature = "mujoco"))]
pub fn run(_: &Args) -> Result<()> {
    ensure!(false, "this ringside was built without MuJoCo: rebuild with `--features mujoco` (scripts/setup.sh does)");
    Ok(())
}
