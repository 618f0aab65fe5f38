//! `ringside bout`: the main job — a two-fighter bout through the coupled loop, written as a bout `.npz`
//! with its physics annotations, and a short summary.

use std::path::PathBuf;

use anyhow::Result;
use ringside_env::{ControllerKind, Env, EnvConfig, PolicyFeedback};
use ringside_motion::metrics;
use ringside_motion::rigid::max_bone_error_m;
use ringside_motion::skeleton::HIPS;
use ringside_motion::{Pose, Skeleton};
use ringside_physics::correction::Mode;
use ringside_physics::dynamic::{summarize_bout, DynamicSummary};
use ringside_physics::volume::{penetration_volumes_cm3, summarize_penetration};
use ringside_physics::{ContactWorld, PenetrationSummary, Ring};
use serde_json::json;

use ringside_cli::cli::physics::parse_mode;
use ringside_cli::progress::bar;

#[derive(clap::Args)]
pub struct Args {
    /// Red's controller: policy (the bundled default reaction policy), scripted (the scripted boxer, a
    /// seeded style) or replay (the bundled capture).
    #[arg(long, default_value = "policy", value_parser = ControllerKind::parse)]
    pub red: ControllerKind,
    /// Blue's controller: policy, scripted or replay (the bundled capture, mirrored).
    #[arg(long, default_value = "policy", value_parser = ControllerKind::parse)]
    pub blue: ControllerKind,
    /// Physics mode: resolve (default), dynamic (simulated bodies with mass), detect or off.
    #[arg(long, default_value = "resolve", value_parser = parse_mode)]
    pub physics: Mode,
    /// Mode dynamic: the cap of the residual root force that helps a fighter stand, as a fraction of its
    /// body weight (default 1; 0 is pure physics).
    #[arg(long)]
    pub assist: Option<f64>,
    /// Frames to generate (30 fps).
    #[arg(long, default_value_t = 1800)]
    pub frames: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Distance between the roots at the start, metres.
    #[arg(long, default_value_t = 0.9)]
    pub start_distance: f64,
    /// The reaction policy's model directory (default: the bundled assets/models/default).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Where to write the bout.
    #[arg(long, default_value = "out/bout.npz")]
    pub out: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Play the policy's 4-frame chunks as predicted, without smoothing their entry (paper fidelity).
    #[arg(long)]
    pub no_chunk_blend: bool,
    /// Also write what each controller proposed on every frame, before the physics corrected or simulated
    /// it (`target_positions`, `target_rotations`): with `--physics dynamic`, the targets the bodies
    /// tracked, and what `ringside train policy` learns a simulated history's next motion from
    #[arg(long)]
    pub targets: bool,
    /// Mode dynamic: what a policy fighter's history receives of its simulated body: contact (the
    /// default: its target moved by what the contacts did to the body, measured against a contact-free
    /// twin of the bout) or body (the simulated pose itself, the motors' lag included).
    #[arg(long, value_parser = PolicyFeedback::parse)]
    pub feedback: Option<PolicyFeedback>,
}

/// Penetration of the written frames measured afresh (independent of the mode the bout ran with).
fn measured_penetration(env: &Env, frames: &[[Pose; 2]], tolerance: f64) -> (usize, usize, f64) {
    let models = env.models().expect("reset before measuring");
    let mut world = ContactWorld::new(models[0].clone(), models[1].clone(), 0.0);
    let mut any = 0;
    let mut over = 0;
    let mut worst: f64 = 0.0;
    for [a, b] in frames {
        let s = PenetrationSummary::of(world.contacts(a, b));
        any += (s.count > 0) as usize;
        over += (s.max_depth_m > tolerance) as usize;
        worst = worst.max(s.max_depth_m);
    }
    (any, over, worst)
}

pub fn run(args: Args) -> Result<()> {
    if args.red == ControllerKind::External || args.blue == ControllerKind::External {
        anyhow::bail!("the command line has no external fighter: use the Python env for that");
    }
    let mut config = EnvConfig {
        controllers: [args.red, args.blue],
        max_frames: args.frames,
        start_distance_m: args.start_distance,
        blend_policy_chunks: !args.no_chunk_blend,
        ..EnvConfig::default()
    };
    config.physics.mode = args.physics;
    if let Some(a) = args.assist {
        if args.physics != Mode::Dynamic {
            anyhow::bail!("--assist applies to --physics dynamic only (this bout runs {})", args.physics.name());
        }
        config.physics.dynamic.assist = a;
    }
    if let Some(f) = args.feedback {
        if args.physics != Mode::Dynamic {
            anyhow::bail!("--feedback applies to --physics dynamic only (this bout runs {})", args.physics.name());
        }
        config.policy_feedback = f;
    }
    if let Some(m) = &args.model {
        config.policy_model = m.clone();
    }
    let tolerance = config.physics.tolerance_m;
    let mut env = Env::new(config)?;
    env.set_recording(true);
    env.set_recording_targets(args.targets);
    env.reset(args.seed)?;
    let progress = bar(args.frames as u64, "bout");
    let mut hits = [0usize; 2];
    let mut blocks = [0usize; 2];
    let mut corrected = 0usize;
    let ended = loop {
        let s = env.step([None, None])?;
        for i in 0..2 {
            hits[i] += s.info.hits[i];
            blocks[i] += s.info.blocks[i];
        }
        corrected += (s.info.max_depth_before_m > tolerance && args.physics == Mode::Resolve) as usize;
        progress.inc(1);
        if s.terminated || s.truncated {
            break s.info.termination;
        }
    };
    progress.finish_and_clear();
    let bout = env.bout();
    if let Some(dir) = args.out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    bout.write(&args.out)?;
    let frames: Vec<[Pose; 2]> = (0..bout.frames()).map(|t| [bout.fighters[0].poses[t], bout.fighters[1].poses[t]]).collect();
    let (pen_frames, over_frames, worst) = measured_penetration(&env, &frames, tolerance);
    let (a, b): (Vec<Pose>, Vec<Pose>) = frames.iter().map(|p| (p[0], p[1])).unzip();
    let volume = summarize_penetration(&penetration_volumes_cm3(&a, &b)?, 0.0);
    let ro = metrics::root_orient(&a, &b)?;
    let (pos_a, pos_b) = (bout.fighters[0].positions(), bout.fighters[1].positions());
    let mut slide = metrics::foot_slide(&pos_a);
    slide.extend(metrics::foot_slide(&pos_b));
    let mut jitter = metrics::jitter(&pos_a, bout.fps);
    jitter.extend(metrics::jitter(&pos_b, bout.fps));
    let bones = BoneCheck::of(&[&a, &b]);
    let fast_of = |me: &[_], them: &[_]| -> Result<f64> {
        let n = metrics::fast_punches(me, them, bout.fps, metrics::FAST_PUNCH_SPEED_MPS)?;
        Ok(metrics::per_minute(n, bout.frames(), bout.fps))
    };
    let fast = [fast_of(&pos_a, &pos_b)?, fast_of(&pos_b, &pos_a)?];
    let dynamic = summarize_bout(&bout);
    let in_ring = frames.iter().filter(|p| p.iter().all(|q| Ring::default().excess(q.positions[HIPS], 0.0) <= 0.0)).count();
    let summary = json!({
        "out": args.out.display().to_string(), "frames": bout.frames(), "seed": args.seed,
        "controllers": [args.red.name(), args.blue.name()], "physics": args.physics.name(), "ended": ended,
        "hits": hits, "blocks": blocks, "frames_corrected": corrected,
        "penetrating_frames": pen_frames, "frames_over_tolerance": over_frames, "max_depth_m": worst,
        "penetration_volume_cm3_mean": volume.mean_volume_cm3_all_frames, "penetration_volume_frames": volume.penetrating_frames,
        "root_orient": ro, "foot_slide_cm": metrics::mean(&slide), "jitter": metrics::mean(&jitter),
        "max_bone_deviation_mm": bones.max_mm, "frames_with_a_bone_over_1mm": bones.frames_over_1mm,
        "frames_both_roots_in_ring": in_ring, "fast_punches_per_min": fast,
        "positions_sha256": bout.positions_digest(), "numerics": bout.metadata.get("numerics"),
        "dynamic": dynamic,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!("bout: {} vs {}, physics {}, {} frames, seed {} -> {}", args.red.name(), args.blue.name(), args.physics.name(), bout.frames(), args.seed, args.out.display());
    if !ended.is_empty() {
        println!("  ended early: {ended}");
    }
    println!("  hits          red {:>4}   blue {:>4}", hits[0], hits[1]);
    println!("  blocks        red {:>4}   blue {:>4}", blocks[0], blocks[1]);
    println!("  fast punches  red {:>4.1}   blue {:>4.1}  per minute (a hand closing on the head faster than {} m/s)", fast[0], fast[1], metrics::FAST_PUNCH_SPEED_MPS);
    println!("  penetration of the written frames (measured afresh): {} frames with contact depth > 0, {} over the {:.0} cm tolerance, deepest {:.1} cm",
        pen_frames, over_frames, 100.0 * tolerance, 100.0 * worst);
    println!("  penetration volume (prisms): {} frames, mean {:.1} cm3 per frame; frames corrected: {}", volume.penetrating_frames, volume.mean_volume_cm3_all_frames, corrected);
    println!("  root orient (RO) {:.1} %   foot sliding {:.2} cm/frame   jitter {:.1} (10 m/s3)", 100.0 * ro, metrics::mean(&slide), metrics::mean(&jitter));
    println!("  bone lengths: largest deviation {:.3} mm from frame 0, {} frame(s) with a bone more than 1 mm off", bones.max_mm, bones.frames_over_1mm);
    println!("  both roots inside the ring on {} of {} frames", in_ring, bout.frames());
    if let Some(d) = &dynamic {
        print_dynamic(d);
    }
    println!("  positions sha256 {} (numerics {})", summary["positions_sha256"].as_str().unwrap_or(""), summary["numerics"]["mode"].as_str().unwrap_or("unused"));
    Ok(())
}

/// The simulated bodies' part of the summary: assist, tracking, falls, and the impacts beside Olympic boxers'.
pub fn print_dynamic(d: &DynamicSummary) {
    println!(
        "  assist (residual root force / body weight)  red {:.2}   blue {:.2}   ({:.0} / {:.0} N, {:.0} / {:.0} N m)",
        d.assist_fraction_bw[0], d.assist_fraction_bw[1], d.assist_force_n[0], d.assist_force_n[1], d.assist_torque_nm[0], d.assist_torque_nm[1]
    );
    println!(
        "  tracking error  red {:.0} mm   blue {:.0} mm   (worst frame {:.0} / {:.0} mm)",
        d.tracking_error_mm[0], d.tracking_error_mm[1], d.worst_frame_error_mm[0], d.worst_frame_error_mm[1]
    );
    println!("  falls  red {}   blue {}   ({} within {} s of a hit taken)", d.falls[0], d.falls[1], d.falls_after_hit, ringside_physics::dynamic::summary::FALL_AFTER_HIT_S);
    println!("  impacts measured: {} hits, {} to the head", d.hits_measured, d.impacts.first().map_or(0, |m| m.n));
    if d.impacts.first().is_some_and(|m| m.n > 0) {
        println!("  impacts of the hits to the head: mean ± sd (Olympic boxers' punches to the face, Walilko et al. 2005)");
        for m in &d.impacts {
            println!("    {:<30} {:>8.1} ± {:<8.1} {:<7} (Olympic {:.1} ± {:.1})", m.measure, m.mean, m.sd, m.unit, m.olympic_mean, m.olympic_sd);
        }
    }
}

/// Bone lengths of every frame against each fighter's frame 0 (what a capsule body needs to be rigid).
struct BoneCheck {
    max_mm: f64,
    frames_over_1mm: usize,
}

impl BoneCheck {
    fn of(fighters: &[&[Pose]]) -> BoneCheck {
        let n = fighters.iter().map(|f| f.len()).min().unwrap_or(0);
        let skeletons: Vec<Skeleton> = fighters.iter().map(|f| Skeleton::measure(&f[0])).collect();
        let (mut max_mm, mut frames_over_1mm) = (0.0f64, 0);
        for t in 0..n {
            let worst = fighters.iter().zip(&skeletons).map(|(f, s)| 1e3 * max_bone_error_m(s, &f[t])).fold(0.0, f64::max);
            max_mm = max_mm.max(worst);
            frames_over_1mm += (worst > 1.0) as usize;
        }
        BoneCheck { max_mm, frames_over_1mm }
    }
}
