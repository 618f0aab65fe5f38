//! Where the time of a scripted-vs-scripted frame goes, one thread: the two boxers' proposals and feedback
//! against the physics (resolve) on the same frames; `Env::step` bout after bout; 64 bouts stepped in turn
//! (as the vector env does: the bouts' state no longer fits the caches); the vector env with physics
//! `resolve` and `off` (the difference is the physics), scripted and replay.
//!
//! `cargo run --release -p ringside-env --example scripted_timing`

use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use ringside_env::sparring::scripted::bundled_library;
use ringside_env::sparring::{ScriptedFighter, Style};
use ringside_env::{ControllerKind, Env, EnvConfig};
use ringside_physics::{BodyModel, Physics, PhysicsConfig};

fn main() {
    let lib = bundled_library().unwrap();
    let frames = 1800usize;
    let bouts = 20u64;
    let (mut t_propose, mut t_physics, mut t_feedback) = (0.0, 0.0, 0.0);
    for seed in 0..bouts {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        let at = [
            glam::DVec3::new(0.0, 0.0, -0.6),
            glam::DVec3::new(0.0, 0.0, 0.6),
        ];
        let mut f: Vec<ScriptedFighter> = (0..2)
            .map(|i| {
                ScriptedFighter::new(
                    lib.clone(),
                    i,
                    Style::sample(&mut rng),
                    lib.stances[0],
                    at[i],
                    at[1 - i],
                    seed * 2 + i as u64,
                )
            })
            .collect();
        let models = [
            Arc::new(BodyModel::from_pose(f[0].pose())),
            Arc::new(BodyModel::from_pose(f[1].pose())),
        ];
        let mut physics = Physics::new(
            models[0].clone(),
            models[1].clone(),
            PhysicsConfig::default(),
        )
        .unwrap();
        for _ in 0..frames {
            let t = Instant::now();
            let cues = [f[0].cues(), f[1].cues()];
            let poses = [*f[0].pose(), *f[1].pose()];
            let p0 = f[0].propose(&poses[1], Some(cues[1]));
            let p1 = f[1].propose(&poses[0], Some(cues[0]));
            let t1 = Instant::now();
            let mut corrected = [p0, p1];
            let report = physics.step(&mut corrected, 1.0 / 30.0).unwrap();
            let t2 = Instant::now();
            f[0].feedback(
                &p0,
                &corrected[0],
                &corrected[1],
                &report.hits,
                &report.blocks,
            );
            f[1].feedback(
                &p1,
                &corrected[1],
                &corrected[0],
                &report.hits,
                &report.blocks,
            );
            let t3 = Instant::now();
            t_propose += (t1 - t).as_secs_f64();
            t_physics += (t2 - t1).as_secs_f64();
            t_feedback += (t3 - t2).as_secs_f64();
        }
    }
    let n = (frames as u64 * bouts) as f64;
    println!(
        "per frame (both fighters): propose {:.2} us, physics resolve {:.2} us, feedback {:.2} us",
        1e6 * t_propose / n,
        1e6 * t_physics / n,
        1e6 * t_feedback / n
    );
    let config = EnvConfig {
        controllers: [ControllerKind::Scripted, ControllerKind::Scripted],
        max_frames: frames,
        ..EnvConfig::default()
    };
    let mut env = Env::new(config).unwrap();
    let t = Instant::now();
    let mut total = 0usize;
    for seed in 0..bouts {
        env.reset(seed).unwrap();
        loop {
            let s = env.step([None, None]).unwrap();
            total += 1;
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    let dt = t.elapsed().as_secs_f64();
    println!("Env::step scripted vs scripted: {:.2} us per frame ({:.0} frames/s, one thread, resets included)", 1e6 * dt / total as f64, total as f64 / dt);
    {
        let mut envs: Vec<Env> = (0..64)
            .map(|_| {
                Env::new(EnvConfig {
                    controllers: [ControllerKind::Scripted, ControllerKind::Scripted],
                    max_frames: frames,
                    ..EnvConfig::default()
                })
                .unwrap()
            })
            .collect();
        for (i, e) in envs.iter_mut().enumerate() {
            e.reset(i as u64).unwrap();
        }
        let t = Instant::now();
        for _ in 0..300 {
            for e in envs.iter_mut() {
                e.step([None, None]).unwrap();
            }
        }
        println!(
            "64 Envs round-robin, no rayon: {:.0} frames/s",
            (300 * 64) as f64 / t.elapsed().as_secs_f64()
        );
        let t = Instant::now();
        for e in envs.iter_mut() {
            for _ in 0..300 {
                e.step([None, None]).unwrap();
            }
        }
        println!(
            "64 Envs one after the other, no rayon: {:.0} frames/s",
            (300 * 64) as f64 / t.elapsed().as_secs_f64()
        );
    }
    for (num_envs, kinds, mode) in [
        (
            64usize,
            [ControllerKind::Scripted, ControllerKind::Scripted],
            ringside_physics::correction::Mode::Resolve,
        ),
        (
            64,
            [ControllerKind::Scripted, ControllerKind::Scripted],
            ringside_physics::correction::Mode::Off,
        ),
        (
            64,
            [ControllerKind::Replay, ControllerKind::Replay],
            ringside_physics::correction::Mode::Resolve,
        ),
        (
            64,
            [ControllerKind::Replay, ControllerKind::Replay],
            ringside_physics::correction::Mode::Off,
        ),
    ] {
        let mut config = EnvConfig {
            controllers: kinds,
            max_frames: frames,
            ..EnvConfig::default()
        };
        config.physics.mode = mode;
        let mut venv = ringside_env::VecEnv::new(config, num_envs, 1).unwrap();
        let mut out = venv.reset(0).unwrap();
        let steps = 36_000 / num_envs;
        let t = Instant::now();
        for _ in 0..steps {
            venv.step(&[], &mut out).unwrap();
        }
        let dt = t.elapsed().as_secs_f64();
        println!(
            "VecEnv ({num_envs} bouts, one thread, {kinds:?}, {}): {:.0} frames/s",
            mode.name(),
            (steps * num_envs) as f64 / dt
        );
    }
}
