//! Generation metrics of spec §6 on held-out bouts, in the reactive and two-agent settings, plus the
//! long-term (1800-frame) sanity checks: no NaN, fighters facing (RO), moving (mean root speed against the
//! data's), staying near the start (largest distance of a root from the initial centre).

use ringside_motion::metrics::{
    apd, foot_slide, frechet_distance, frechet_distances, jitter, mean, perclip_feature, perframe_feature, pertrans_feature, root_orient,
    twoagent_perclip_feature, twoagent_perframe_feature, twoagent_pertrans_feature,
};
use ringside_motion::root::root_frames;
use ringside_motion::pose::joint_positions as pos;
use ringside_motion::rotation::angle_between;
use ringside_motion::Pose;
use serde::Serialize;

use crate::error::Result;
use crate::policy::Policy;

/// Motion quality of one setting (spec §6): generated motion against the held-out data.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ModeMetrics {
    /// FID of per-frame features.
    pub fid_perframe: f64,
    /// FID of per-transition features.
    pub fid_pertrans: f64,
    /// FID of per-clip features.
    pub fid_perclip: f64,
    /// Jitter of the generated motion, 10 m/s³.
    pub jitter: f64,
    /// Foot sliding of the generated motion, cm per frame.
    pub foot_slide_cm: f64,
    /// Frames whose root orientation is off (facing away), %.
    pub root_orient_pct: f64,
    /// Average pairwise distance between samples: the diversity of the generated motion.
    pub apd: f64,
    /// Jitter of the held-out data, 10 m/s³.
    pub gt_jitter: f64,
    /// Foot sliding of the held-out data, cm per frame.
    pub gt_foot_slide_cm: f64,
    /// Root-orientation flags of the held-out data, %.
    pub gt_root_orient_pct: f64,
    /// Per-frame, per-transition and per-clip FID of each of the K samples (the first is the `fid_*` above):
    /// their spread says how much of a difference between two models one sample can tell.
    pub fid_samples: Vec<[f64; 3]>,
}

/// A long two-agent rollout of the policy against itself.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LongTerm {
    /// Frames generated.
    pub frames: usize,
    /// Whether every generated number is finite.
    pub finite: bool,
    /// Frames whose root orientation is off (facing away), %.
    pub root_orient_pct: f64,
    /// Mean horizontal root speed of the generated fighters (m/s) and of the data.
    pub mean_root_speed: f64,
    /// Mean horizontal root speed of the data, m/s.
    pub data_root_speed: f64,
    /// Largest horizontal distance of either root from the initial midpoint (m).
    pub max_dist_from_centre: f64,
    /// Frames with both roots inside the ring of the data (the sparring ring: a square of half side
    /// [`RING_HALF_SIDE_M`] centred on the world origin), % of frames.
    pub inside_ring_pct: f64,
    /// Largest |x| or |z| of either root (m): inside the ring while at most [`RING_HALF_SIDE_M`].
    pub max_root_coord: f64,
    /// Mean distance between the two fighters' roots, metres.
    pub mean_fighter_distance: f64,
    /// Foot sliding (cm per frame) and jitter of both generated fighters.
    pub foot_slide_cm: f64,
    /// Jitter of both generated fighters, 10 m/s³.
    pub jitter: f64,
}

/// The evaluation of a model: the reactive and two-agent settings and the long rollout.
#[derive(Clone, Debug, Default, Serialize)]
pub struct EvalReport {
    /// Reactive: the opponent replays the held-out data.
    pub reactive: ModeMetrics,
    /// Two-agent: both fighters are generated.
    pub two_agent: ModeMetrics,
    /// The long two-agent rollout.
    pub long_term: LongTerm,
}

/// Half the side of the sparring set's ring (m), centred on the world origin: the physics crate's default.
pub use ringside_motion::features::RING_HALF_SIDE_M;

fn root_speed(p: &[Pose], fps: f64) -> Vec<f64> {
    let r = root_frames(p);
    r.windows(2).map(|w| (w[1].position - w[0].position).length() * fps).collect()
}

/// The FIDs of each sample's feature set to the data's, NaN where one cannot be computed; the data's
/// covariance is decomposed once for all the samples, or, when one of them fails, each pair on its own.
fn fids(gt: &[Vec<f64>], samples: &[&[Vec<f64>]]) -> Vec<f64> {
    frechet_distances(gt, samples)
        .unwrap_or_else(|_| samples.iter().map(|s| frechet_distance(gt, s).unwrap_or(f64::NAN)).collect())
}

/// `test` holds (name, agent, opponent) held-out pose sequences at the model rate; `k` samples for APD.
pub fn evaluate(policy: &Policy, test: &[(String, Vec<Pose>, Vec<Pose>)], k: usize, long_frames: usize) -> Result<EvalReport> {
    let fps = policy.cfg.train.fps;
    let mut rep = EvalReport::default();
    for mode in 0..2 {
        // The FID features of the data and of each sample: per-frame, per-transition, per-clip.
        let mut gt: [Vec<Vec<f64>>; 3] = [vec![], vec![], vec![]];
        let mut pd: Vec<[Vec<Vec<f64>>; 3]> = (0..k.max(1)).map(|_| [vec![], vec![], vec![]]).collect();
        let features = |x: &[Pose], y: &[Pose], into: &mut [Vec<Vec<f64>>; 3]| -> Result<()> {
            let [f, t, c] = into;
            if mode == 0 {
                f.extend(perframe_feature(x));
                t.extend(pertrans_feature(x, fps));
                c.extend(perclip_feature(x));
            } else {
                f.extend(twoagent_perframe_feature(x, y)?);
                t.extend(twoagent_pertrans_feature(x, y, fps)?);
                c.extend(twoagent_perclip_feature(x, y)?);
            }
            Ok(())
        };
        let (mut jit, mut fs, mut ro, mut apds) = (vec![], vec![], vec![], vec![]);
        let (mut gjit, mut gfs, mut gro) = (vec![], vec![], vec![]);
        for (_, a, o) in test.iter().filter(|(_, a, _)| a.len() >= 40) {
            let n = a.len() / 4 * 4;
            let (a, o) = (&a[..n], &o[..n]);
            let mut samples = Vec::new();
            for s in 0..k.max(1) {
                tch::manual_seed(66 + s as i64);
                let (pa, po) = if mode == 0 {
                    (policy.reactive(a, o)?, o.to_vec())
                } else {
                    policy.two_agent(&a[..4], &o[..4], n - 4)?
                };
                let (pa, po) = (&pa[..n], &po[..n]);
                let first = pd[s][0].len();
                features(pa, po, &mut pd[s])?;
                if s == 0 {
                    features(a, o, &mut gt)?;
                    jit.extend(jitter(&pos(pa), fps));
                    fs.extend(foot_slide(&pos(pa)));
                    gjit.extend(jitter(&pos(a), fps));
                    gfs.extend(foot_slide(&pos(a)));
                    if mode == 1 {
                        jit.extend(jitter(&pos(po), fps));
                        fs.extend(foot_slide(&pos(po)));
                        gjit.extend(jitter(&pos(o), fps));
                        gfs.extend(foot_slide(&pos(o)));
                    }
                    ro.push(root_orient(pa, po)?);
                    gro.push(root_orient(a, o)?);
                }
                samples.push(pd[s][0][first..].to_vec());
            }
            if samples.len() >= 2 {
                apds.push(apd(&samples)?);
            }
        }
        let per_feature: Vec<Vec<f64>> =
            (0..3).map(|i| fids(&gt[i], &pd.iter().map(|p| &p[i][..]).collect::<Vec<_>>())).collect();
        let fid_samples: Vec<[f64; 3]> =
            (0..pd.len()).map(|s| [per_feature[0][s], per_feature[1][s], per_feature[2][s]]).collect();
        let m = ModeMetrics {
            fid_perframe: fid_samples[0][0],
            fid_pertrans: fid_samples[0][1],
            fid_perclip: fid_samples[0][2],
            fid_samples,
            jitter: mean(&jit),
            foot_slide_cm: mean(&fs),
            root_orient_pct: 100.0 * mean(&ro),
            apd: mean(&apds),
            gt_jitter: mean(&gjit),
            gt_foot_slide_cm: mean(&gfs),
            gt_root_orient_pct: 100.0 * mean(&gro),
        };
        if mode == 0 {
            rep.reactive = m;
        } else {
            rep.two_agent = m;
        }
    }
    if let Some((_, a, o)) = test.iter().find(|(_, a, _)| a.len() >= 8) {
        tch::manual_seed(66);
        let (pa, po) = policy.two_agent(&a[..4], &o[..4], long_frames)?;
        let finite = pa.iter().chain(&po).all(|p| p.check_values("long-term").is_ok());
        let ra = root_frames(&pa);
        let rb = root_frames(&po);
        let c = (ra[0].position + rb[0].position) * 0.5;
        let dist = |p: glam::DVec3| ((p.x - c.x).powi(2) + (p.z - c.z).powi(2)).sqrt();
        let mut sp = root_speed(&pa, fps);
        sp.extend(root_speed(&po, fps));
        let mut dsp = Vec::new();
        for (_, a, o) in test {
            dsp.extend(root_speed(a, fps));
            dsp.extend(root_speed(o, fps));
        }
        let coord = |p: glam::DVec3| p.x.abs().max(p.z.abs());
        let inside: Vec<f64> = ra.iter().zip(&rb).map(|(x, y)| f64::from(coord(x.position).max(coord(y.position)) <= RING_HALF_SIDE_M)).collect();
        rep.long_term = LongTerm {
            frames: pa.len(),
            finite,
            root_orient_pct: 100.0 * root_orient(&pa, &po).unwrap_or(f64::NAN),
            mean_root_speed: mean(&sp),
            data_root_speed: mean(&dsp),
            max_dist_from_centre: ra.iter().chain(&rb).map(|r| dist(r.position)).fold(0.0, f64::max),
            inside_ring_pct: 100.0 * mean(&inside),
            max_root_coord: ra.iter().chain(&rb).map(|r| coord(r.position)).fold(0.0, f64::max),
            mean_fighter_distance: mean(&ra.iter().zip(&rb).map(|(x, y)| (x.position - y.position).length()).collect::<Vec<_>>()),
            foot_slide_cm: mean(&[&pa, &po].iter().flat_map(|c| foot_slide(&pos(c))).collect::<Vec<_>>()),
            jitter: mean(&[&pa, &po].iter().flat_map(|c| jitter(&pos(c), fps)).collect::<Vec<_>>()),
        };
    }
    Ok(rep)
}

/// Head and hands errors of spec §6.6 and motion quality of one setting of the sparse-control model.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SparseMetrics {
    /// Mean over frames (from frame 4) and the 3 joints of the position error, cm.
    pub position_error_cm: f64,
    /// Mean geodesic angle between GT and generated head and hands orientations, degrees.
    pub rotation_error_deg: f64,
    /// Jitter of the generated motion, 10 m/s³.
    pub jitter: f64,
    /// Foot sliding of the generated motion, cm per frame.
    pub foot_slide_cm: f64,
}

/// The sparse-control model's evaluation.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SparseReport {
    /// The sparse-control model, reactive setting (the opponent replays the GT).
    pub reactive: SparseMetrics,
    /// Two-agent setting of §5.6: the opponent runs the reactive model.
    pub two_agent: SparseMetrics,
    /// The reactive model (no control input) in the reactive setting, scored against the same head and hands:
    /// what the signals add.
    pub uncontrolled: SparseMetrics,
}

fn sparse_errors(gt: &[Pose], pd: &[Pose], fps: f64) -> SparseMetrics {
    use ringside_motion::skeleton::VR3;
    let n = gt.len().min(pd.len());
    let (mut pe, mut re) = (Vec::new(), Vec::new());
    for f in 4..n {
        let mut e = 0.0;
        for &j in VR3.iter() {
            e += (gt[f].positions[j] - pd[f].positions[j]).length() * 100.0;
            re.push(angle_between(&gt[f].rotations[j], &pd[f].rotations[j]).to_degrees());
        }
        pe.push(e / VR3.len() as f64);
    }
    SparseMetrics {
        position_error_cm: mean(&pe),
        rotation_error_deg: mean(&re),
        jitter: mean(&jitter(&pos(&pd[..n]), fps)),
        foot_slide_cm: mean(&foot_slide(&pos(&pd[..n]))),
    }
}

/// The sparse-control model `sparse` on held-out (name, agent, opponent) sequences: the generated agent is
/// steered by the GT agent's head and hands; `reactive` is the opponent's model in the two-agent setting and
/// the uncontrolled comparison. (The geodesic angle is clamped to [−1, 1] before acos, unlike the reference.)
pub fn evaluate_sparse(sparse: &Policy, reactive: &Policy, test: &[(String, Vec<Pose>, Vec<Pose>)]) -> Result<SparseReport> {
    let fps = sparse.cfg.train.fps;
    let mut parts: [Vec<(SparseMetrics, usize)>; 3] = Default::default();
    for (_, a, o) in test.iter().filter(|(_, a, _)| a.len() >= 40) {
        let n = a.len().min(o.len()) / 4 * 4;
        let (a, o) = (&a[..n], &o[..n]);
        tch::manual_seed(66);
        parts[0].push((sparse_errors(a, &sparse.reactive(a, o)?, fps), n));
        tch::manual_seed(66);
        parts[1].push((sparse_errors(a, &sparse.two_agent_sparse(reactive, a, o)?.0, fps), n));
        tch::manual_seed(66);
        parts[2].push((sparse_errors(a, &reactive.reactive(a, o)?, fps), n));
    }
    // Frame-weighted means over sequences.
    let avg = |v: &[(SparseMetrics, usize)]| {
        let w: f64 = v.iter().map(|(_, n)| *n as f64).sum::<f64>().max(1.0);
        let f = |g: &dyn Fn(&SparseMetrics) -> f64| v.iter().map(|(m, n)| g(m) * *n as f64).sum::<f64>() / w;
        SparseMetrics {
            position_error_cm: f(&|m| m.position_error_cm),
            rotation_error_deg: f(&|m| m.rotation_error_deg),
            jitter: f(&|m| m.jitter),
            foot_slide_cm: f(&|m| m.foot_slide_cm),
        }
    };
    Ok(SparseReport { reactive: avg(&parts[0]), two_agent: avg(&parts[1]), uncontrolled: avg(&parts[2]) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PolicyConfig;
    use crate::train::test_support::trained_policy;

    #[test]
    fn each_of_the_k_samples_gets_its_fids_and_the_first_is_the_reported_one() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let (_dir, bout, p) = trained_policy(&PolicyConfig::tiny(), 40);
        let (a, o) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
        let test = vec![("synthetic".to_string(), a[..80].to_vec(), o[..80].to_vec())];
        let rep = evaluate(&p, &test, 2, 8).unwrap();
        for (name, m) in [("reactive", &rep.reactive), ("two-agent", &rep.two_agent)] {
            assert_eq!(m.fid_samples.len(), 2, "{name}");
            assert_eq!(m.fid_samples[0], [m.fid_perframe, m.fid_pertrans, m.fid_perclip], "{name}");
            assert!(m.fid_samples.iter().flatten().all(|f| f.is_finite() && *f >= 0.0), "{name}: {:?}", m.fid_samples);
            assert_ne!(m.fid_samples[0], m.fid_samples[1], "{name}: two draws, two FIDs");
            assert!(m.apd > 0.0, "{name}: APD {}", m.apd);
        }
    }
}
