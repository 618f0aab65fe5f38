//! How far inside its support each starting guard's centre of mass lies, in mode `dynamic`: a body-mode
//! agent (red, zero action) against the replayed capture 3 m away, per seed. A rigid body with a margin near
//! zero tips over however stiff its joints (`docs/research-log/standing-without-assist.md`).
//!
//! `cargo run --release -p ringside-env --example balance_margin [-- FIRST LAST]`

use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig};
use ringside_physics::correction::Mode;

fn main() -> anyhow::Result<()> {
    let args: Vec<u64> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let (first, last) = match args[..] {
        [a, b] => (a, b),
        [] => (0, 9),
        _ => anyhow::bail!("expected FIRST LAST (seeds)"),
    };
    let mut config = EnvConfig {
        controllers: [ControllerKind::External, ControllerKind::Replay],
        action_mode: ActionMode::Body,
        frames_per_step: 1,
        start_distance_m: 3.0,
        agent_assist: Some(0.0),
        ..EnvConfig::default()
    };
    config.physics.mode = Mode::Dynamic;
    let mut env = Env::new(config)?;
    let zero = vec![0f32; env.action_dim()];
    println!("seed  margin at frame 1 (cm)  margin at frame 10 (cm)");
    for seed in first..=last {
        env.reset(seed)?;
        let mut margins = Vec::new();
        for frame in 1..=10 {
            env.step([Some(&zero), None])?;
            if frame == 1 || frame == 10 {
                let world = env.physics_mut().and_then(|p| p.dynamic_world()).expect("mode dynamic");
                margins.push(world.balance_margin_m(0).map_or("no support".to_string(), |m| format!("{:.1}", 100.0 * m)));
            }
        }
        println!("{seed:>4}  {:>22}  {:>23}", margins[0], margins[1]);
    }
    Ok(())
}
