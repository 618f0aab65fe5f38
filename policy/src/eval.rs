//! Generation metrics of spec §6 on held-out bouts, in the reactive and two-agent settings, plus the
//! long-term (1800-frame) sanity checks: no NaN, fighters facing (RO), moving (mean root speed against the
//! data's), staying near the start (largest distance of a root from the initial centre).

use ringside_motion::metrics::{
    apd, foot_slide, frechet_distance, jitter, mean, perclip_feature, perframe_feature, pertrans_feature, root_orient,
    twoagent_perclip_feature, twoagent_perframe_feature, twoagent_pertrans_feature,
};
use ringside_motion::root::root_frames;
use ringside_motion::Pose;
use serde::Serialize;

use crate::error::Result;
use crate::policy::Policy;

#[derive(Clone, Debug, Default, Serialize)]
pub struct ModeMetrics {
    pub fid_perframe: f64,
    pub fid_pertrans: f64,
    pub fid_perclip: f64,
    pub jitter: f64,
    pub foot_slide_cm: f64,
    pub root_orient_pct: f64,
    pub apd: f64,
    pub gt_jitter: f64,
    pub gt_foot_slide_cm: f64,
    pub gt_root_orient_pct: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct LongTerm {
    pub frames: usize,
    pub finite: bool,
    pub root_orient_pct: f64,
    /// Mean horizontal root speed of the generated fighters (m/s) and of the data.
    pub mean_root_speed: f64,
    pub data_root_speed: f64,
    /// Largest horizontal distance of either root from the initial midpoint (m).
    pub max_dist_from_centre: f64,
    pub mean_fighter_distance: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct EvalReport {
    pub reactive: ModeMetrics,
    pub two_agent: ModeMetrics,
    pub long_term: LongTerm,
}

fn root_speed(p: &[Pose], fps: f64) -> Vec<f64> {
    let r = root_frames(p);
    r.windows(2).map(|w| (w[1].position - w[0].position).length() * fps).collect()
}

fn fid(gt: &[Vec<f64>], pd: &[Vec<f64>]) -> f64 {
    frechet_distance(gt, pd).unwrap_or(f64::NAN)
}

/// `test` holds (name, agent, opponent) held-out pose sequences at the model rate; `k` samples for APD.
pub fn evaluate(policy: &Policy, test: &[(String, Vec<Pose>, Vec<Pose>)], k: usize, long_frames: usize) -> Result<EvalReport> {
    let fps = policy.cfg.train.fps;
    let mut rep = EvalReport::default();
    for mode in 0..2 {
        let (mut gt_f, mut pd_f, mut gt_t, mut pd_t, mut gt_c, mut pd_c) = (vec![], vec![], vec![], vec![], vec![], vec![]);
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
                if s == 0 {
                    if mode == 0 {
                        pd_f.extend(perframe_feature(pa));
                        pd_t.extend(pertrans_feature(pa, fps));
                        pd_c.extend(perclip_feature(pa));
                        gt_f.extend(perframe_feature(a));
                        gt_t.extend(pertrans_feature(a, fps));
                        gt_c.extend(perclip_feature(a));
                    } else {
                        pd_f.extend(twoagent_perframe_feature(pa, po)?);
                        pd_t.extend(twoagent_pertrans_feature(pa, po, fps)?);
                        pd_c.extend(twoagent_perclip_feature(pa, po)?);
                        gt_f.extend(twoagent_perframe_feature(a, o)?);
                        gt_t.extend(twoagent_pertrans_feature(a, o, fps)?);
                        gt_c.extend(twoagent_perclip_feature(a, o)?);
                    }
                    let pos = |p: &[Pose]| p.iter().map(|q| q.positions).collect::<Vec<_>>();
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
                samples.push(if mode == 0 { perframe_feature(pa) } else { twoagent_perframe_feature(pa, po)? });
            }
            if samples.len() >= 2 {
                apds.push(apd(&samples)?);
            }
        }
        let m = ModeMetrics {
            fid_perframe: fid(&gt_f, &pd_f),
            fid_pertrans: fid(&gt_t, &pd_t),
            fid_perclip: fid(&gt_c, &pd_c),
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
        let finite = pa.iter().chain(&po).all(|p| p.check_finite("long-term").is_ok());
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
        rep.long_term = LongTerm {
            frames: pa.len(),
            finite,
            root_orient_pct: 100.0 * root_orient(&pa, &po).unwrap_or(f64::NAN),
            mean_root_speed: mean(&sp),
            data_root_speed: mean(&dsp),
            max_dist_from_centre: ra.iter().chain(&rb).map(|r| dist(r.position)).fold(0.0, f64::max),
            mean_fighter_distance: mean(&ra.iter().zip(&rb).map(|(x, y)| (x.position - y.position).length()).collect::<Vec<_>>()),
        };
    }
    Ok(rep)
}
