//! Diagnostics of one bout: jitter by joint and by action label, punch outcomes.
use std::path::PathBuf;

use ringside_env::sparring::generator::{generate, BoutOptions};
use ringside_env::sparring::labels::Action;
use ringside_env::sparring::library::{labels_path, Library};
use ringside_motion::metrics::jitter;

fn main() -> anyhow::Result<()> {
    let bvh = PathBuf::from("assets/mocap/Boxing_Toes.bvh");
    let lib = Library::load(&bvh, &labels_path(&bvh))?;
    let seed: u64 = std::env::args().nth(1).map_or(Ok(1), |s| s.parse())?;
    let bits: u32 = std::env::args().nth(2).map_or(Ok(0), |s| s.parse())?;
    ringside_env::sparring::synthesis::DIAG.store(bits, std::sync::atomic::Ordering::Relaxed);
    if bits == 98 { replay(&lib); return Ok(()); }
    if bits == 99 { segment_jitter(&lib); return Ok(()); }
    let b = generate(&lib, &BoutOptions { seconds: 60.0, seed, stance: None });
    let flags = ringside_env::sparring::synthesis::BLENDING.with(|v| v.borrow().clone());
    for i in 0..2 {
        let pos: Vec<_> = b.fighters[i].iter().map(|p| p.positions).collect();
        let jit = jitter(&pos, 30.0);
        let (mut sb, mut nb, mut sn, mut nn) = (0.0, 0, 0.0, 0);
        for (k, v) in jit.iter().enumerate() {
            // frames k..k+3 involved; blending if any of them blends
            let bl = (k..k + 4).any(|t| flags[2 * t + i]);
            if bl { sb += v; nb += 1 } else { sn += v; nn += 1 }
        }
        eprintln!("fighter {i}: blending windows {nb} jitter {:.1}; clean windows {nn} jitter {:.1}", sb / nb as f64, sn / nn as f64);
    }
    let mut by_label = vec![(0.0, 0usize); Action::ALL.len()];
    let mut by_joint = vec![0.0; 21];
    let mut n = 0usize;
    for i in 0..2 {
        let pos: Vec<_> = b.fighters[i].iter().map(|p| p.positions).collect();
        let jit = jitter(&pos, 30.0);
        for (k, v) in jit.iter().enumerate() {
            let l = b.labels[i][k + 1] as usize;
            by_label[l].0 += v;
            by_label[l].1 += 1;
        }
        for w in pos.windows(4) {
            for j in 0..21 {
                by_joint[j] += ((w[3][j] - w[0][j]) - 3.0 * (w[2][j] - w[1][j])).length() * 27000.0 / 10.0;
            }
            n += 1;
        }
        let mut top: Vec<(f64, usize)> = jit.iter().enumerate().map(|(k, v)| (*v, k)).collect();
        top.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (v, k) in top.iter().take(8) {
            let labs: Vec<&str> = (k.saturating_sub(2)..k + 5).map(|t| Action::from_id(b.labels[i][t.min(b.frames() - 1)]).unwrap().name()).collect();
            eprintln!("fighter {i} frame {k} jitter {v:.0} labels {labs:?}");
        }
    }
    for (l, (s, c)) in by_label.iter().enumerate() {
        if *c > 0 {
            eprintln!("{:<14} frames {:>5} jitter {:.1}", Action::ALL[l].name(), c, s / *c as f64);
        }
    }
    for j in 0..21 {
        eprintln!("{:<14} {:.1}", ringside_motion::skeleton::JOINT_NAMES[j], by_joint[j] / n as f64);
    }
    let mut c: Vec<f64> = b.punches.iter().map(|p| p.aim_correction_m).collect();
    c.sort_by(f64::total_cmp);
    let n = b.punches.len();
    let count = |o: Option<ringside_env::sparring::boxer::Outcome>| b.punches.iter().filter(|p| p.outcome == o).count();
    eprintln!("OUTCOMES n {n} head {} body {} blocked {} miss {}", count(Some(ringside_env::sparring::boxer::Outcome::HitHead)), count(Some(ringside_env::sparring::boxer::Outcome::HitBody)), count(Some(ringside_env::sparring::boxer::Outcome::Blocked)), count(None));
    for p in &b.punches {
        let dl = Action::from_id(b.labels[1 - p.attacker][p.frame]).unwrap().name();
        eprintln!("PUNCH {} {} {:?} closest {:.2} corr {:.2} defender {dl}", p.frame, p.action, p.outcome, p.closest_head_m, p.aim_correction_m);
    }
    eprintln!("AIM corrections: median {:.2} p90 {:.2} max {:.2}", c[c.len() / 2], c[c.len() * 9 / 10], c[c.len() - 1]);
    {
        let mut st = ringside_env::sparring::stats::Stats::new();
        st.add(&b);
        let f = st.figures();
        eprintln!("TOTAL jitter {:.2} fs {:.3} ro {:.1} landed {:?} react {:.1} random {:.1}", f.jitter, f.fs_cm_per_frame, f.ro_percent, f.landed_per_fighter_minute, f.reaction_after_onset_percent, f.reaction_after_random_percent);
    }
    {
        let d: Vec<f64> = (0..b.frames()).map(|t| {
            let a = b.fighters[0][t].positions[0];
            let c = b.fighters[1][t].positions[0];
            ((a.x - c.x).powi(2) + (a.z - c.z).powi(2)).sqrt()
        }).collect();
        let mut h = [0usize; 8];
        for v in &d { h[((v / 0.25) as usize).min(7)] += 1; }
        eprintln!("DIST histogram (0.25 m bins) {h:?}; styles {} / {}", b.styles[0].name, b.styles[1].name);
    }
    let mut last = 0;
    for t in 0..300 {
        if b.onsets[0][t] {
            eprint!("{}:{}({}) ", t, Action::from_id(b.labels[0][t]).unwrap().name(), t - last);
            last = t;
        }
    }
    eprintln!();
    for i in 0..2 {
        let d = ringside_env::sparring::stats::defensive_onsets(&b, i).len();
        let a = ringside_env::sparring::stats::attack_onsets(&b, i).len();
        let all = b.onsets[i].iter().filter(|&&x| x).count();
        eprintln!("fighter {i}: attack onsets {a}, defensive onsets {d}, all onsets {all} per minute");
    }
    Ok(())
}

#[allow(dead_code)]
pub fn segment_jitter(lib: &Library) {
    use ringside_motion::resample::resample;
    let cap = ringside_env::sparring::library::load_capture(std::path::Path::new("assets/mocap/Boxing_Toes.bvh")).unwrap();
    let labels = ringside_env::sparring::LabelFile::read(std::path::Path::new("assets/mocap/Boxing_Toes.labels.json")).unwrap();
    for s in &labels.segments {
        let sub = ringside_motion::Clip::new(100.0, cap.poses[s.start..s.end].to_vec());
        let c = resample(&sub, 30.0, 0.0).unwrap();
        let j = jitter(&c.positions(), 30.0);
        eprintln!("real {:<14} {:>5}..{:<5} jitter {:.1}", s.label, s.start, s.end, j.iter().sum::<f64>() / j.len() as f64);
    }
    let _ = lib;
}

#[allow(dead_code)]
pub fn replay(lib: &Library) {
    use ringside_env::sparring::synthesis::Body;
    for (c, clip) in lib.clips.iter().enumerate().take(12) {
        let mut body = Body::new(lib, c, 0, glam::DVec3::ZERO, 0.0);
        let mut pos = Vec::new();
        for _ in 0..clip.len() {
            body.step_root(lib, None, 0.0, 0.0);
            body.build_pose(lib);
            pos.push(body.pose.positions);
        }
        let j = jitter(&pos, 30.0);
        eprintln!("replay {:?} {:?} {:?} frames {} jitter {:.1}", clip.action, clip.stance, clip.source, clip.len(), j.iter().sum::<f64>() / j.len().max(1) as f64);
    }
}
