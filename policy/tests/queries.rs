//! Queries: a given latent replaces the diffusion sample, an offset is added to it, noise given by the caller
//! makes the step repeatable; and the sparse-control model's two-agent mode (spec §5.6).

use ringside_policy::testutil::synthetic_bout;
use ringside_policy::{History, LatentChoice, Policy, PolicyConfig, Query};
use tch::Device;

fn policy(sparse: bool) -> Policy {
    ringside_policy::set_threads(1);
    tch::manual_seed(21);
    let cfg = if sparse { PolicyConfig::tiny().with_sparse() } else { PolicyConfig::tiny() };
    Policy::random(cfg, Device::Cpu)
}

fn noise(code: usize, k: usize) -> Vec<f32> {
    (0..code).map(|i| (((i * 31 + k * 17) % 23) as f32 / 11.5) - 1.0).collect()
}

fn query<'a>(own: &'a History, opp: &'a History, noise: &'a [f32], latent: LatentChoice<'a>) -> Query<'a> {
    Query { noise: Some(noise), latent, ..Query::new(own, opp) }
}

#[test]
fn given_latents_offsets_and_noise() {
    let p = policy(false);
    let bout = synthetic_bout(40, 30.0);
    let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
    let (ha, hb) = p.start(&a[..4], &b[..4]).unwrap();
    let code = p.cfg.vq.code_dim;
    let (n1, n2) = (noise(code, 1), noise(code, 2));
    let (n1, n2) = (n1.as_slice(), n2.as_slice());
    let q = |n, latent| query(&ha, &hb, n, latent);
    let sampled = p.predict(&[q(n1, LatentChoice::Sampled)]).unwrap().pop().unwrap();
    // The same noise, the same step; other noise, another latent.
    assert_eq!(p.predict(&[q(n1, LatentChoice::Sampled)]).unwrap()[0].latent, sampled.latent);
    assert_ne!(p.predict(&[q(n2, LatentChoice::Sampled)]).unwrap()[0].latent, sampled.latent);
    // A zero offset changes nothing, bit for bit; an offset moves the latent by itself.
    let zero = vec![0f32; code];
    let z0 = p.predict(&[q(n1, LatentChoice::Offset(&zero))]).unwrap().pop().unwrap();
    assert_eq!(z0.latent, sampled.latent);
    assert_eq!(z0.features, sampled.features);
    let d: Vec<f32> = (0..code).map(|i| 0.1 * i as f32 / code as f32).collect();
    let off = p.predict(&[q(n1, LatentChoice::Offset(&d))]).unwrap().pop().unwrap();
    for k in 0..code {
        assert!((off.latent[k] - sampled.latent[k] - d[k]).abs() < 1e-5, "offset element {k}");
    }
    // A given latent is the new latent whatever the noise, and the decoder's frames follow from it alone.
    let given: Vec<f32> = (0..code).map(|i| (i as f32 * 0.37).sin()).collect();
    let g1 = p.predict(&[q(n1, LatentChoice::Given(&given))]).unwrap().pop().unwrap();
    let g2 = p.predict(&[q(n2, LatentChoice::Given(&given))]).unwrap().pop().unwrap();
    assert_eq!(g1.latent, given);
    assert_eq!(g1.features, g2.features);
    assert_ne!(g1.features, sampled.features);
    // Mixed in one batch, each query keeps its own choice.
    let both = p.predict(&[q(n1, LatentChoice::Sampled), q(n2, LatentChoice::Given(&given))]).unwrap();
    assert!(both[0].latent.iter().zip(&sampled.latent).all(|(x, y)| (x - y).abs() < 1e-5));
    assert_eq!(both[1].latent, given);
    // Wrong sizes name the query.
    let short = vec![0f32; code - 1];
    let e = p.predict(&[q(n1, LatentChoice::Sampled), q(n1, LatentChoice::Given(&short))]).unwrap_err().to_string();
    assert!(e.contains("latent action of query 1"), "{e}");
}

#[test]
fn the_sparse_model_two_agent_mode_runs_against_a_reactive_model() {
    let sparse = policy(true);
    let reactive = policy(false);
    let bout = synthetic_bout(48, 30.0);
    let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
    tch::manual_seed(1);
    let (ga, gb) = sparse.two_agent_sparse(&reactive, a, b).unwrap();
    assert_eq!((ga.len(), gb.len()), (48, 48));
    assert!(ga.iter().chain(&gb).all(|q| q.check_values("generated").is_ok()));
    assert_eq!(ga[..4], a[..4]);
    // The roles are not interchangeable.
    let e = reactive.two_agent_sparse(&sparse, a, b).unwrap_err().to_string();
    assert!(e.contains("sparse-control model"), "{e}");
    let e = sparse.two_agent_sparse(&sparse, a, b).unwrap_err().to_string();
    assert!(e.contains("reactive model"), "{e}");
    // The sparse model needs its signals.
    let (ha, hb) = sparse.start(&a[..4], &b[..4]).unwrap();
    let e = sparse.predict(&[Query::new(&ha, &hb)]).unwrap_err().to_string();
    assert!(e.contains("needs control signals"), "{e}");
}

#[test]
fn a_corrected_frame_without_a_correction_is_the_predicted_frame_and_with_one_moves_it() {
    let p = policy(false);
    let bout = synthetic_bout(40, 30.0);
    let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
    let (h0, hb) = p.start(&a[..4], &b[..4]).unwrap();
    tch::manual_seed(2);
    let pred = p.predict(&[Query::new(&h0, &hb)]).unwrap().pop().unwrap();
    let (mut plain, mut same, mut moved) = (h0.clone(), h0.clone(), h0.clone());
    let pose = plain.push_predicted(&pred.features[0]);
    let root = plain.last().root;
    same.push_corrected(&pred.features[0], pose, root);
    assert_eq!(same.last().agent, plain.last().agent, "no correction: the predicted frame, bit for bit");
    assert_eq!(same.last().vel, plain.last().vel);
    // A correction 2 cm sideways: the stored pose and root are the corrected ones, the velocities carry
    // the displacement, and the root motion of the feature is recomputed.
    let shift = glam::DVec3::new(0.02, 0.0, 0.0);
    let mut moved_root = root;
    moved_root.position += shift;
    moved.push_corrected(&pred.features[0], pose.translated(shift), moved_root);
    assert_eq!(moved.last().pose.positions[0], pose.positions[0] + shift);
    assert_eq!(moved.last().root.position, moved_root.position);
    let dv = moved.last().vel[5] - plain.last().vel[5];
    assert!((dv - shift * 30.0).length() < 1e-9, "velocity change {dv:?}");
    assert_ne!(moved.last().agent, plain.last().agent);
}
