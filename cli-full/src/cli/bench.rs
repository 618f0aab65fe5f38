//! `ringside bench physics`: per-frame cost of the physics, against MuJoCo's collision on the same capsules.

use std::sync::Arc;
use std::time::Instant;

use anyhow::Result;
use ringside_motion::Pose;
use ringside_physics::bench::{bench, capture_bout, BenchResult};
use ringside_physics::body::{Segment, N_CAPSULES};
use ringside_env::{ControllerKind, EnvConfig, VecEnv};
use ringside_physics::correction::Mode;
use ringside_physics::{BodyModel, ContactWorld, PhysicsConfig};
use serde_json::json;

use ringside_cli::input::asset;

#[derive(clap::Subcommand)]
pub enum Which {
    /// Detect and resolve per frame, and collision-only Rapier vs MuJoCo on the same capsules.
    Physics(PhysicsArgs),
    /// ms per generated frame per fighter, Rust vs PyTorch on the same network.
    Policy(crate::cli::bench_policy::Args),
    /// ms per stage-2 training step, Rust vs PyTorch on the same networks and optimiser.
    Train(ringside_policy::cli::TrainBenchArgs),
    /// Frames per second of the vector env (bouts stepped in parallel, physics `resolve`).
    Env(EnvArgs),
}

#[derive(clap::Args, Clone)]
pub struct EnvArgs {
    /// Bouts stepped together.
    #[arg(long, default_value_t = 64)]
    pub num_envs: usize,
    /// Threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Steps timed per round (after 10 warm-up steps).
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
    /// Timed rounds per pairing, one after the other in the same bouts; the figure is their median (a
    /// burst of machine noise spoils one round, not the figure).
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Time only this pairing (repeatable; default: all of them).
    #[arg(long, value_enum)]
    pub only: Vec<Pairing>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The controller pairings `bench env` times.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pairing {
    /// Scripted vs scripted (target 100 000 frames/s on 2 cores).
    Scripted,
    /// Scripted vs scripted in physics `dynamic`, simulated bodies (target 2 000 frames/s on 2 cores).
    ScriptedDynamic,
    /// Replay vs replay.
    Replay,
    /// External (body actions, the default) vs replay.
    External,
    /// External (body actions, the default) vs scripted.
    ExternalScripted,
    /// Policy vs policy, batched and bout by bout (target 2 000 frames/s).
    Policy,
}

#[derive(clap::Args)]
pub struct PhysicsArgs {
    /// How many times the bout (the capture against a mirrored copy, 921 frames at 30 fps) is replayed.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(which: Which) -> Result<()> {
    match which {
        Which::Physics(a) => physics(a),
        Which::Env(a) => env(a),
        Which::Policy(a) => crate::cli::bench_policy::run(a),
        Which::Train(a) => ringside_policy::cli::run_bench_train(a),
    }
}

/// Mean microseconds per call of `f` over every frame, `repeats` times (after one warm-up pass).
fn time_per_frame(frames: usize, repeats: usize, mut f: impl FnMut(usize)) -> f64 {
    (0..frames).for_each(&mut f);
    let t = Instant::now();
    for _ in 0..repeats {
        (0..frames).for_each(&mut f);
    }
    t.elapsed().as_secs_f64() * 1e6 / (frames * repeats) as f64
}

#[cfg(feature = "mujoco")]
fn mujoco_us(models: [&Arc<BodyModel>; 2], segs: &[[[Segment; N_CAPSULES]; 2]], repeats: usize) -> Result<Option<f64>> {
    let mut world = ringside_physics::mujoco::MujocoWorld::new([models[0], models[1]], 2.45)?;
    Ok(Some(time_per_frame(segs.len(), repeats, |t| {
        std::hint::black_box(world.contacts_of_segments(&segs[t]).len());
    })))
}

#[cfg(not(feature = "mujoco"))]
fn mujoco_us(_: [&Arc<BodyModel>; 2], _: &[[[Segment; N_CAPSULES]; 2]], _: usize) -> Result<Option<f64>> {
    Ok(None)
}

fn physics(args: PhysicsArgs) -> Result<()> {
    let bout = capture_bout(&asset(ringside_motion::assets::CAPTURE)?, 30.0, 7.0, 0.8)?;
    let result: BenchResult = bench(&bout, &PhysicsConfig::default(), args.repeats)?;
    let [m0, m1] = &bout.models;
    let frames: &[[Pose; 2]] = &bout.frames;
    // Rapier's step on every frame (the like-for-like peer of MuJoCo's collision), and the query as the
    // physics runs it, with the exact test in front.
    let rapier_timed = |skip_apart: bool| {
        let mut world = ContactWorld::new(m0.clone(), m1.clone(), 0.0);
        world.set_skip_when_apart(skip_apart);
        let us = time_per_frame(frames.len(), args.repeats, |t| {
            std::hint::black_box(world.contacts(&frames[t][0], &frames[t][1]).len());
        });
        (us, world.rapier_steps() as f64 / world.queries() as f64)
    };
    let (rapier_us, _) = rapier_timed(false);
    let (query_us, rapier_share) = rapier_timed(true);
    let segs: Vec<[[Segment; N_CAPSULES]; 2]> = frames.iter().map(|[a, b]| [m0.placed(a), m1.placed(b)]).collect();
    let mujoco = mujoco_us([m0, m1], &segs, args.repeats)?;
    let report = json!({
        "frames": result.frames, "repeats": args.repeats, "capsules_per_fighter": N_CAPSULES,
        "detect_us_per_frame": result.detect_us_per_frame, "resolve_us_per_frame": result.resolve_us_per_frame,
        "dynamic_us_per_frame": result.dynamic_us_per_frame, "dynamic_over_resolve": result.dynamic_us_per_frame / result.resolve_us_per_frame,
        "dynamic_seconds_per_60_s_bout": result.dynamic_us_per_frame * 1800.0 / 1e6, "dynamic_rate_hz": PhysicsConfig::default().dynamic.rate_hz,
        "dynamic_max_depth_m": result.dynamic_max_depth_m,
        "rapier_collision_us_per_frame": rapier_us, "mujoco_collision_us_per_frame": mujoco,
        "rapier_over_mujoco": mujoco.map(|m| rapier_us / m),
        "query_as_run_us_per_frame": query_us, "share_of_queries_running_rapier": rapier_share,
        "contacts_per_frame": result.contacts_per_frame, "max_depth_after_m": result.max_depth_after_m,
        "mean_joint_displacement_m": result.mean_joint_displacement_m,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!("bench physics: the capture against a mirrored copy, {} frames x {} repeats, one thread", result.frames, args.repeats);
    println!("  detect  (contacts, hits, floor, ring)    {:>8.2} us/frame", result.detect_us_per_frame);
    println!("  resolve (detect + correction)            {:>8.2} us/frame", result.resolve_us_per_frame);
    println!(
        "  dynamic (simulated bodies, {} Hz)        {:>8.1} us/frame ({:.0}x resolve): a 60 s bout in {:.2} s on one core ({:.0}x real time; target 30x); deepest {:.2} cm",
        PhysicsConfig::default().dynamic.rate_hz,
        result.dynamic_us_per_frame,
        result.dynamic_us_per_frame / result.resolve_us_per_frame,
        result.dynamic_us_per_frame * 1800.0 / 1e6,
        1e6 / 30.0 / result.dynamic_us_per_frame,
        100.0 * result.dynamic_max_depth_m
    );
    println!(
        "    resolve result: deepest penetration after correction {:.2} cm, mean joint displacement {:.2} cm",
        100.0 * result.max_depth_after_m,
        100.0 * result.mean_joint_displacement_m
    );
    println!("  collision only, Rapier (every frame)     {:>8.2} us/frame ({} capsules per fighter)", rapier_us, N_CAPSULES);
    match mujoco {
        Some(m) => {
            println!("  collision only, MuJoCo (kinematics+collision) {:>8.2} us/frame", m);
            println!("  Rapier / MuJoCo                          {:>8.2}x", rapier_us / m);
        }
        None => println!("  MuJoCo: not built in (--features mujoco)"),
    }
    println!(
        "  contact query with the exact test in front {:>7.2} us/frame (Rapier's step on {:.0} % of the frames)",
        query_us,
        100.0 * rapier_share
    );
    Ok(())
}

/// Frames per second of one controller pairing through the vector env.
fn env_fps(controllers: [ControllerKind; 2], args: &EnvArgs) -> Result<f64> {
    env_fps_with(controllers, args, true, 1, Mode::Resolve)
}

fn env_fps_with(controllers: [ControllerKind; 2], args: &EnvArgs, batched: bool, policy_threads: usize, physics: Mode) -> Result<f64> {
    let mut config = EnvConfig { controllers, max_frames: 1800, ..EnvConfig::default() };
    config.physics.mode = physics;
    let mut venv = VecEnv::new(config, args.num_envs, args.threads)?;
    venv.set_batched_policy(batched);
    venv.set_policy_threads(policy_threads)?;
    let actions = vec![0f32; args.num_envs * venv.externals().len() * venv.action_dim()];
    let mut out = venv.reset(0)?;
    for _ in 0..10 {
        venv.step(&actions, &mut out)?;
    }
    let mut fps = Vec::with_capacity(args.rounds.max(1));
    for _ in 0..args.rounds.max(1) {
        let t = Instant::now();
        for _ in 0..args.steps {
            venv.step(&actions, &mut out)?;
        }
        fps.push((args.num_envs * args.steps) as f64 / t.elapsed().as_secs_f64());
    }
    fps.sort_by(f64::total_cmp);
    Ok(fps[fps.len() / 2])
}

fn env(args: EnvArgs) -> Result<()> {
    let threads = if args.threads == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { args.threads };
    let wanted = |p: Pairing| args.only.is_empty() || args.only.contains(&p);
    let time = |p: Pairing, kinds: [ControllerKind; 2]| -> Result<Option<f64>> { if wanted(p) { env_fps(kinds, &args).map(Some) } else { Ok(None) } };
    let scripted = time(Pairing::Scripted, [ControllerKind::Scripted, ControllerKind::Scripted])?;
    let replay = time(Pairing::Replay, [ControllerKind::Replay, ControllerKind::Replay])?;
    let external = time(Pairing::External, [ControllerKind::External, ControllerKind::Replay])?;
    let external_scripted = time(Pairing::ExternalScripted, [ControllerKind::External, ControllerKind::Scripted])?;
    let scripted_dynamic = if wanted(Pairing::ScriptedDynamic) {
        // Simulated bodies cost a millisecond a frame: a tenth of the steps.
        let dynamic_args = EnvArgs { steps: (args.steps / 10).max(4), ..args.clone() };
        Some(env_fps_with([ControllerKind::Scripted, ControllerKind::Scripted], &dynamic_args, true, 1, Mode::Dynamic)?)
    } else {
        None
    };
    let (policy, policy_unbatched, policy_torch_threads) = if wanted(Pairing::Policy) {
        // The policy is slower by orders of magnitude: a tenth of the steps (at least one policy round).
        let policy_args = EnvArgs { steps: (args.steps / 10).max(4), ..args.clone() };
        let pp = [ControllerKind::Policy, ControllerKind::Policy];
        let torch_threads = (threads > 1).then(|| env_fps_with(pp, &policy_args, true, threads, Mode::Resolve)).transpose()?;
        (Some(env_fps(pp, &policy_args)?), Some(env_fps_with(pp, &policy_args, false, 1, Mode::Resolve)?), torch_threads)
    } else {
        (None, None, None)
    };
    let report = json!({
        "policy_vs_policy_fps": policy, "policy_vs_policy_unbatched_fps": policy_unbatched, "policy_vs_policy_torch_threads_fps": policy_torch_threads, "policy_target_fps": 2_000,"num_envs": args.num_envs, "threads": threads, "steps": args.steps, "rounds": args.rounds, "physics": "resolve",
        "scripted_vs_scripted_fps": scripted, "scripted_target_fps_on_2_cores": 100_000,
        "replay_vs_replay_fps": replay, "external_vs_replay_fps": external,
        "external_vs_scripted_fps": external_scripted,
        "scripted_vs_scripted_dynamic_fps": scripted_dynamic, "scripted_dynamic_target_fps_on_2_cores": 2_000});
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "bench env: {} bouts, {} thread(s), physics resolve unless a line says otherwise; median of {} rounds of {} steps",
        args.num_envs,
        threads,
        args.rounds.max(1),
        args.steps
    );
    let line = |name: &str, fps: Option<f64>, tail: &str| {
        if let Some(fps) = fps {
            println!("  {name:<36}{fps:>8.0} frames/s{tail}");
        }
    };
    line("scripted vs scripted", scripted, " (target 100000 on 2 cores)");
    line("replay vs replay", replay, "");
    line("external (body actions) vs replay", external, "");
    line("external (body actions) vs scripted", external_scripted, "");
    line("scripted vs scripted, physics dynamic", scripted_dynamic, " (target 2000 on 2 cores)");
    line("policy vs policy (default model)", policy, &format!(" (target 2000), inference batched across the {} bouts", args.num_envs));
    if let (Some(b), Some(u)) = (policy, policy_unbatched) {
        line("policy vs policy, bout by bout", Some(u), &format!(": batching gives {:.2}x", b / u));
    }
    if let (Some(b), Some(t)) = (policy, policy_torch_threads) {
        line(
            &format!("policy vs policy, {threads} libtorch threads"),
            Some(t),
            &format!(": {:.2}x one thread (set_policy_threads; bouts then depend on the thread count)", t / b),
        );
    }
    Ok(())
}
