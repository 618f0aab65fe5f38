//! What an agent on a simulated body sees and controls: the body block of its observation, its own assist
//! (and only its own), and hits scored by gated, capped impulse.

use ringside_env::{ControllerKind, Env, EnvConfig, RewardWeights, BODY_STATE_DIM, OBS_DIM};
use ringside_physics::correction::Mode;
use ringside_physics::dynamic::GRAVITY_MPS2;

/// Offsets in the body block (ringside_env::body_observation's table).
const FORCES: usize = OBS_DIM + 57;
const SOLES: usize = OBS_DIM + 76;
const ASSIST: usize = OBS_DIM + 78;
const FALLEN: usize = OBS_DIM + 80;

fn config(controllers: [ControllerKind; 2]) -> EnvConfig {
    let mut c = EnvConfig { controllers, max_frames: 600, normalize_observations: false, ..EnvConfig::default() };
    c.physics.mode = Mode::Dynamic;
    c
}

#[test]
fn the_body_block_is_there_in_dynamic_only() {
    let mut dynamic = Env::new(config([ControllerKind::External, ControllerKind::Scripted])).unwrap();
    assert_eq!(dynamic.obs_dim(), OBS_DIM + BODY_STATE_DIM);
    let (obs, _) = dynamic.reset(0).unwrap();
    assert_eq!(obs[0].len(), OBS_DIM + BODY_STATE_DIM);
    let mut kinematic = config([ControllerKind::External, ControllerKind::Scripted]);
    kinematic.physics.mode = Mode::Resolve;
    let mut kinematic = Env::new(kinematic).unwrap();
    assert_eq!(kinematic.obs_dim(), OBS_DIM);
    assert_eq!(kinematic.reset(0).unwrap().0[0].len(), OBS_DIM);
}

#[test]
fn the_soles_carry_the_standing_body_and_a_hit_shows_as_a_contact_force() {
    let mut env = Env::new(config([ControllerKind::Scripted, ControllerKind::Scripted])).unwrap();
    env.reset(3).unwrap();
    let weight_n = 75.0 * GRAVITY_MPS2;
    let (mut sole_sum, mut frames, mut hit_forces) = (0.0, 0, Vec::new());
    loop {
        let s = env.step([None, None]).unwrap();
        let raw = env.raw_observations().unwrap();
        assert!(raw.iter().all(|o| o.iter().all(|x| x.is_finite())), "a raw observation is not finite");
        sole_sum += (raw[0][SOLES] + raw[0][SOLES + 1]) as f64;
        frames += 1;
        for d in 0..2 {
            if s.info.hits[1 - d] > 0 {
                hit_forces.push(raw[d][FORCES..SOLES].iter().copied().fold(0.0f32, f32::max));
            }
            assert_eq!(raw[d][ASSIST], 1.0, "the default assist is 1 body weight");
            assert!(raw[d][FALLEN] == 0.0 || raw[d][FALLEN] == 1.0);
        }
        if s.terminated || s.truncated {
            break;
        }
    }
    let mean_bw = sole_sum / frames as f64 / weight_n;
    println!("soles' mean floor force {mean_bw:.2} body weights over {frames} frames; contact force on hit frames {hit_forces:?} N");
    // The floor holds the body up (the assist's part is the rest): the soles carry a good part of its weight.
    assert!((0.5..2.0).contains(&mean_bw), "the soles carry {mean_bw:.2} body weights on average");
    assert!(!hit_forces.is_empty(), "no hit in 20 s of scripted sparring");
    assert!(hit_forces.iter().all(|f| *f > 0.0), "a hit with no contact force on the struck body: {hit_forces:?}");
}

#[test]
fn the_agent_s_assist_is_its_own_and_a_curriculum_can_change_it() {
    let mut c = config([ControllerKind::External, ControllerKind::Scripted]);
    c.agent_assist = Some(0.5);
    let mut env = Env::new(c).unwrap();
    let (obs, _) = env.reset(0).unwrap();
    assert_eq!(obs[0][ASSIST], 0.5, "the agent's assist");
    assert_eq!(obs[1][ASSIST], 1.0, "the scripted boxer keeps the default");
    env.set_assist(0.25).unwrap();
    let action = vec![0f32; env.action_dim()];
    env.step([Some(&action), None]).unwrap();
    let raw = env.raw_observations().unwrap();
    assert_eq!((raw[0][ASSIST], raw[1][ASSIST]), (0.25, 1.0));
    // And the next bout starts with it.
    assert_eq!(env.reset(1).unwrap().0[0][ASSIST], 0.25);
    for bad in [f64::NAN, -0.1, 11.0] {
        let e = env.set_assist(bad).unwrap_err().to_string();
        assert!(e.contains("agent_assist"), "{e}");
    }
    let mut kinematic = EnvConfig::default();
    kinematic.agent_assist = Some(0.5);
    let e = Env::new(kinematic).err().expect("an assist without dynamic physics is refused").to_string();
    assert!(e.contains("agent_assist") && e.contains("dynamic"), "{e}");
}

#[test]
fn a_hit_scores_its_impulse_gated_and_capped() {
    let w = RewardWeights { hit_gate_ns: 2.0, hit_cap_ns: 10.0, ..RewardWeights::default() };
    assert_eq!(w.scored_impulse_ns(1.5), 0.0);
    assert_eq!(w.scored_impulse_ns(3.5), 3.5);
    assert_eq!(w.scored_impulse_ns(14.0), 10.0);
    let open = RewardWeights::default();
    assert_eq!(open.scored_impulse_ns(0.1), 0.1);
    assert_eq!(open.scored_impulse_ns(40.0), 40.0);
    let mut named = RewardWeights::default();
    named.set("hit_gate_ns", 2.0).unwrap();
    assert_eq!(named.hit_gate_ns, 2.0);
    assert!(named.set("hit_cap_ns", -1.0).unwrap_err().contains("hit_cap_ns"));
    assert!(named.set("no_such_term", 1.0).unwrap_err().contains("hit_gate_ns"));
}
