//! `ringside study PATH... [--against PATH...]`: the physical-plausibility figures of a set of bouts, per bout
//! and pooled, measured afresh on the stored motion (so bouts made anywhere compare): penetration frames and
//! mean volume (the paper's Table 12), the contact-impact counts #OF, #OF-AB and their ratio (Table 13),
//! jitter, foot sliding, RO, bone-length deviation, the largest joint step, hits, blocks, and the ground
//! figures of physics-aware motion papers (ground penetration, floating). With `--against`, a second set
//! beside the first.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ringside_motion::rigid::max_bone_error_m;
use ringside_motion::{Pose, Skeleton};
use ringside_physics::correction::Mode;
use ndarray::ArrayD;
use ringside_physics::dynamic::summary::impact_stats;
use ringside_physics::dynamic::{summarize_bout, MeasureStats};
use ringside_physics::PhysicsConfig;
use serde::Serialize;

use crate::cli::physics::{run_bout, simulated, Timeline};
use crate::cli::report::quality;
use crate::cli::study_plots::{bout_chart, bout_chart_path, pooled_chart};
use crate::input::{open, BvhOptions, Format};
use crate::progress::bar;

/// Height of the lowest joint centre above which a fighter counts as floating, metres: a foot flat on the
/// floor keeps its toe joint centre a few centimetres up (the README gives the bundled capture's heights),
/// so only more than this is off the ground.
pub const FLOAT_TOLERANCE_M: f64 = 0.05;

/// Arguments of `ringside study`.
#[derive(clap::Args)]
pub struct Args {
    /// Bouts (.npz, DuoBox .npy) or folders of them (their .npz and .npy files, sorted by name).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// A second set of bouts or folders (e.g. the reference data), shown beside the first.
    #[arg(long, num_args = 1..)]
    pub against: Vec<PathBuf>,
    /// The rate the motion metrics (jitter, foot sliding) are computed at; physics runs on the stored frames.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Print JSON (every bout and the pooled figures of each set).
    #[arg(long, conflicts_with_all = ["csv", "markdown"])]
    pub json: bool,
    /// Print CSV: one row per bout and one pooled row per set.
    #[arg(long, conflicts_with = "markdown")]
    pub csv: bool,
    /// Print Markdown tables.
    #[arg(long)]
    pub markdown: bool,
    /// Write PNG charts here: one per bout (`A_<name>.png`: penetration, contacts, hits, root distance over
    /// time) and `pooled.png` (each set's distributions).
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
}

/// The figures of one bout, or of a set pooled (counts summed, means weighted by frames, the ratio of the
/// summed counts, maxima over bouts).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Figures {
    /// The bout's path, or the set's name (`A`, `B`) for a pooled row.
    pub name: String,
    /// Bouts measured (1 for one bout).
    pub bouts: usize,
    /// Stored frames measured, summed over the bouts.
    pub frames: usize,
    /// Stored frames per second (of the first bout, for a pooled row).
    pub fps: f64,
    /// Frames where the capsule bodies interpenetrate (any depth).
    pub penetration_frames: usize,
    /// Deepest capsule penetration, cm.
    pub max_depth_cm: f64,
    /// Table 12: frames whose penetration volume (prisms of 5 cm) is above zero.
    pub volume_frames: usize,
    /// Table 12: the mean penetration volume over those frames, cm³ (`None` when there are none).
    pub mean_volume_cm3: Option<f64>,
    /// Table 13: frames where a hand of one fighter touches the other (both directions pooled).
    pub contact_frames: usize,
    /// Table 13: #OF, contact frames where the opponent's root moves toward the puncher (both directions).
    pub of: usize,
    /// Table 13: #OF-AB, #OF frames where the puncher's root also moves away (both directions).
    pub of_ab: usize,
    /// Table 13: #OF-AB / #OF (`None` when #OF is 0).
    pub of_ab_ratio: Option<f64>,
    /// Hits landed, red + blue.
    pub hits: usize,
    /// Blocks made, red + blue.
    pub blocks: usize,
    /// Mean jitter at `--fps`, 10 m/s³.
    pub jitter: f64,
    /// Mean foot sliding at `--fps`, cm per contact frame.
    pub foot_slide_cm: f64,
    /// Fraction of frames whose headings are more than 45° from facing each other.
    pub root_orient: f64,
    /// The largest difference of a bone's length from its frame-0 length, cm.
    pub max_bone_deviation_cm: f64,
    /// The largest distance any joint moves in one stored frame, cm.
    pub max_joint_step_cm: f64,
    /// The largest distance the root (Hips) moves in one stored frame, cm.
    pub max_root_step_cm: f64,
    /// Mean over frames and fighters of how far the lowest joint is below the floor, cm.
    pub ground_penetration_cm: f64,
    /// Mean over frames and fighters of how far the lowest joint is above FLOAT_TOLERANCE_M, cm.
    pub floating_cm: f64,
    /// Simulated bouts (physics `dynamic`): the mean residual root force over body weight (both fighters).
    pub assist_bw: Option<f64>,
    /// ... the residual work, J (both fighters).
    pub assist_work_j: Option<f64>,
    /// ... the mean joint tracking error, mm (both fighters).
    pub tracking_error_mm: Option<f64>,
    /// ... falls (both fighters).
    pub falls: Option<usize>,
    /// ... falls within 1 s of a hit taken (both fighters).
    pub falls_after_hit: Option<usize>,
    /// ... the impact measures of the hits to the head, beside Olympic boxers' punches.
    pub impacts: Vec<MeasureStats>,
    /// The `impacts` rows (for pooling).
    #[serde(skip)]
    pub impact_rows: Option<ArrayD<f32>>,
    /// The bout's per-frame series (empty for a pooled row), for the plots.
    #[serde(skip)]
    pub timeline: Timeline,
}

/// Measures one two-fighter bout.
pub fn measure(path: &Path, fps: f64, bvh: &BvhOptions) -> Result<Figures> {
    let bout = open(path, bvh)?.bout;
    let name = path.display().to_string();
    if bout.fighters.len() != 2 {
        bail!("{name}: a study needs two-fighter bouts; this one has {} fighter(s)", bout.fighters.len());
    }
    let config = PhysicsConfig { mode: Mode::Detect, touch_within_margin: simulated(&bout), ..PhysicsConfig::default() };
    let (_, _, s) = run_bout(&bout, config, true).with_context(|| name.clone())?;
    let dynamic = summarize_bout(&bout).zip(bout.arrays.get("impacts").cloned());
    let volume = s.volume_before.as_ref().expect("run_bout measures the volume when asked");
    let impact = s.impact_after.as_ref().expect("run_bout measures the contact impact when asked");
    let n = s.frames;

    if n < 2 {
        bail!("{name}: {n} frame(s) is too short for the metrics");
    }
    let (_, quality) = quality(&bout.fighters, fps, &name)?;
    let (mut bone, mut step, mut root_step, mut below, mut above) = (0.0f64, 0.0f64, 0.0f64, 0.0, 0.0);
    for c in &bout.fighters {
        let poses: &[Pose] = &c.poses[..n];
        let skeleton = Skeleton::measure(&poses[0]);
        for (t, p) in poses.iter().enumerate() {
            bone = bone.max(max_bone_error_m(&skeleton, p));
            if t > 0 {
                let d = p.positions.iter().zip(&poses[t - 1].positions).map(|(a, b)| (*a - *b).length());
                step = step.max(d.fold(0.0, f64::max));
                root_step = root_step.max((p.positions[0] - poses[t - 1].positions[0]).length());
            }
            let low = p.positions.iter().map(|q| q.y).fold(f64::INFINITY, f64::min);
            below += (-low).max(0.0);
            above += (low - FLOAT_TOLERANCE_M).max(0.0);
        }
    }
    Ok(Figures {
        name,
        bouts: 1,
        frames: n,
        fps: bout.fps,
        penetration_frames: s.penetrating_frames_before,
        max_depth_cm: 100.0 * s.max_depth_before_m,
        volume_frames: volume.penetrating_frames,
        mean_volume_cm3: volume.mean_volume_cm3_penetrating_frames,
        contact_frames: impact.pooled.contact_frames,
        of: impact.pooled.of,
        of_ab: impact.pooled.of_ab,
        of_ab_ratio: impact.pooled.ratio,
        hits: s.hits.iter().sum(),
        blocks: s.blocks.iter().sum(),
        jitter: quality.jitter,
        foot_slide_cm: quality.foot_slide_cm,
        root_orient: quality.root_orient.expect("a study bout has two fighters"),
        max_bone_deviation_cm: 100.0 * bone,
        max_joint_step_cm: 100.0 * step,
        max_root_step_cm: 100.0 * root_step,
        ground_penetration_cm: 100.0 * below / (2 * n) as f64,
        floating_cm: 100.0 * above / (2 * n) as f64,
        assist_bw: dynamic.as_ref().map(|(d, _)| 0.5 * (d.assist_fraction_bw[0] + d.assist_fraction_bw[1])),
        assist_work_j: dynamic.as_ref().map(|(d, _)| d.assist_work_j[0] + d.assist_work_j[1]),
        tracking_error_mm: dynamic.as_ref().map(|(d, _)| 0.5 * (d.tracking_error_mm[0] + d.tracking_error_mm[1])),
        falls: dynamic.as_ref().map(|(d, _)| d.falls[0] + d.falls[1]),
        falls_after_hit: dynamic.as_ref().map(|(d, _)| d.falls_after_hit),
        impacts: dynamic.as_ref().map(|(d, _)| d.impacts.clone()).unwrap_or_default(),
        impact_rows: dynamic.map(|(_, i)| i),
        timeline: s.timeline,
    })
}

/// A set's figures pooled: counts summed, per-frame means weighted by frames, ratios of summed counts.
pub fn pool(name: &str, bouts: &[Figures]) -> Figures {
    let frames: usize = bouts.iter().map(|b| b.frames).sum();
    let weighted = |f: &dyn Fn(&Figures) -> f64| bouts.iter().map(|b| f(b) * b.frames as f64).sum::<f64>() / frames.max(1) as f64;
    let max = |f: &dyn Fn(&Figures) -> f64| bouts.iter().map(f).fold(0.0, f64::max);
    let sum = |f: &dyn Fn(&Figures) -> usize| bouts.iter().map(f).sum::<usize>();
    let volume_frames = sum(&|b| b.volume_frames);
    let volume_total: f64 = bouts.iter().map(|b| b.mean_volume_cm3.unwrap_or(0.0) * b.volume_frames as f64).sum();
    let (of, of_ab) = (sum(&|b| b.of), sum(&|b| b.of_ab));
    // The simulated figures pool over the simulated bouts only.
    let sim: Vec<&Figures> = bouts.iter().filter(|b| b.assist_bw.is_some()).collect();
    let sim_frames: usize = sim.iter().map(|b| b.frames).sum();
    let sim_weighted = |f: &dyn Fn(&Figures) -> Option<f64>| {
        (!sim.is_empty()).then(|| sim.iter().map(|b| f(b).unwrap_or(0.0) * b.frames as f64).sum::<f64>() / sim_frames.max(1) as f64)
    };
    let sim_sum = |f: &dyn Fn(&Figures) -> Option<usize>| (!sim.is_empty()).then(|| sim.iter().filter_map(|b| f(b)).sum::<usize>());
    let rows: Vec<ndarray::ArrayView2<f32>> =
        sim.iter().filter_map(|b| b.impact_rows.as_ref()).filter_map(|a| a.view().into_dimensionality::<ndarray::Ix2>().ok()).collect();
    let impact_rows = (!rows.is_empty()).then(|| ndarray::concatenate(ndarray::Axis(0), &rows).map(|a| a.into_dyn()).ok()).flatten();
    Figures {
        name: name.to_string(),
        bouts: bouts.len(),
        frames,
        fps: bouts.first().map_or(0.0, |b| b.fps),
        penetration_frames: sum(&|b| b.penetration_frames),
        max_depth_cm: max(&|b| b.max_depth_cm),
        volume_frames,
        mean_volume_cm3: (volume_frames > 0).then(|| volume_total / volume_frames as f64),
        contact_frames: sum(&|b| b.contact_frames),
        of,
        of_ab,
        of_ab_ratio: (of > 0).then(|| of_ab as f64 / of as f64),
        hits: sum(&|b| b.hits),
        blocks: sum(&|b| b.blocks),
        jitter: weighted(&|b| b.jitter),
        foot_slide_cm: weighted(&|b| b.foot_slide_cm),
        root_orient: weighted(&|b| b.root_orient),
        max_bone_deviation_cm: max(&|b| b.max_bone_deviation_cm),
        max_joint_step_cm: max(&|b| b.max_joint_step_cm),
        max_root_step_cm: max(&|b| b.max_root_step_cm),
        ground_penetration_cm: weighted(&|b| b.ground_penetration_cm),
        floating_cm: weighted(&|b| b.floating_cm),
        assist_bw: sim_weighted(&|b| b.assist_bw),
        assist_work_j: (!sim.is_empty()).then(|| sim.iter().filter_map(|b| b.assist_work_j).sum()),
        tracking_error_mm: sim_weighted(&|b| b.tracking_error_mm),
        falls: sim_sum(&|b| b.falls),
        falls_after_hit: sim_sum(&|b| b.falls_after_hit),
        impacts: impact_rows.as_ref().map(impact_stats).unwrap_or_default(),
        impact_rows,
        timeline: Timeline::default(),
    }
}

/// The bout files named by `paths`: files as given, folders as their .npz and .npy files sorted by name.
pub fn collect(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let named: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| matches!(Format::of(f), Ok(Format::BoutNpz | Format::DuoBoxNpy)))
                .collect();
            // A bout's name on something that is not a file (a folder `x.npz`) is said, not silently passed over.
            let (mut found, skipped): (Vec<PathBuf>, Vec<PathBuf>) = named.into_iter().partition(|f| f.is_file());
            for s in &skipped {
                eprintln!("ringside: warning: {}: named like a bout but not a file; skipped", s.display());
            }
            found.sort();
            if found.is_empty() {
                bail!("{}: the folder holds no bout (.npz or .npy)", p.display());
            }
            out.extend(found);
        } else if p.exists() {
            out.push(p.clone());
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    Ok(out)
}

#[derive(Serialize)]
struct Set {
    name: String,
    bouts: Vec<Figures>,
    pooled: Figures,
}

fn measure_set(name: &str, paths: &[PathBuf], args: &Args) -> Result<Set> {
    let files = collect(paths)?;
    let progress = bar(files.len() as u64, name);
    let mut bouts = Vec::with_capacity(files.len());
    for f in &files {
        bouts.push(measure(f, args.fps, &args.bvh)?);
        progress.inc(1);
    }
    progress.finish_and_clear();
    let pooled = pool(&format!("{name} (pooled)"), &bouts);
    Ok(Set { name: name.to_string(), bouts, pooled })
}

/// Column name, and the cell of one bout or pooled row.
type Column = (&'static str, fn(&Figures) -> String);

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

const COLUMNS: &[Column] = &[
    ("bouts", |f| f.bouts.to_string()),
    ("frames", |f| f.frames.to_string()),
    ("pen frames", |f| f.penetration_frames.to_string()),
    ("max depth cm", |f| format!("{:.2}", f.max_depth_cm)),
    ("vol frames", |f| f.volume_frames.to_string()),
    ("mean vol cm3", |f| opt(f.mean_volume_cm3, 1)),
    ("contacts", |f| f.contact_frames.to_string()),
    ("#OF", |f| f.of.to_string()),
    ("#OF-AB", |f| f.of_ab.to_string()),
    ("ratio", |f| opt(f.of_ab_ratio, 3)),
    ("hits", |f| f.hits.to_string()),
    ("blocks", |f| f.blocks.to_string()),
    ("jitter", |f| format!("{:.2}", f.jitter)),
    ("FS cm", |f| format!("{:.3}", f.foot_slide_cm)),
    ("RO %", |f| format!("{:.1}", 100.0 * f.root_orient)),
    ("bone dev cm", |f| format!("{:.2}", f.max_bone_deviation_cm)),
    ("max step cm", |f| format!("{:.1}", f.max_joint_step_cm)),
    ("root step cm", |f| format!("{:.1}", f.max_root_step_cm)),
    ("ground pen cm", |f| format!("{:.3}", f.ground_penetration_cm)),
    ("float cm", |f| format!("{:.3}", f.floating_cm)),
    ("assist BW", |f| opt(f.assist_bw, 3)),
    ("track mm", |f| opt(f.tracking_error_mm, 1)),
    ("falls", |f| f.falls.map_or_else(|| "-".into(), |n| format!("{n} ({} after a hit)", f.falls_after_hit.unwrap_or(0)))),
];

fn rows(set: &Set) -> Vec<&Figures> {
    set.bouts.iter().chain(std::iter::once(&set.pooled)).collect()
}

fn print_table(sets: &[Set], markdown: bool) {
    for set in sets {
        let mut header = vec!["bout".to_string()];
        header.extend(COLUMNS.iter().map(|c| c.0.to_string()));
        let body: Vec<Vec<String>> = rows(set)
            .into_iter()
            .map(|f| std::iter::once(f.name.clone()).chain(COLUMNS.iter().map(|c| (c.1)(f))).collect())
            .collect();
        print_grid(&format!("set {}", set.name), &header, &body, markdown);
        print_impacts(set, markdown);
    }
    if let [a, b] = sets {
        // The paper's layout: one row per figure, the sets side by side.
        let header = vec!["pooled".to_string(), a.name.clone(), b.name.clone()];
        let body: Vec<Vec<String>> =
            COLUMNS.iter().map(|c| vec![c.0.to_string(), (c.1)(&a.pooled), (c.1)(&b.pooled)]).collect();
        print_grid("side by side", &header, &body, markdown);
    }
}

/// A simulated set's impacts pooled, beside the Olympic boxers' punches to the face.
fn print_impacts(set: &Set, markdown: bool) {
    let m = &set.pooled.impacts;
    if m.first().is_none_or(|x| x.n == 0) {
        return;
    }
    let header: Vec<String> = ["measure", "hits to the head", "mean", "sd", "median", "max", "Olympic boxers (Walilko et al. 2005)"].map(String::from).to_vec();
    let body: Vec<Vec<String>> = m
        .iter()
        .map(|x| {
            vec![
                format!("{} ({})", x.measure, x.unit),
                x.n.to_string(),
                format!("{:.1}", x.mean),
                format!("{:.1}", x.sd),
                format!("{:.1}", x.median),
                format!("{:.1}", x.max),
                format!("{:.1} ± {:.1}", x.olympic_mean, x.olympic_sd),
            ]
        })
        .collect();
    print_grid(&format!("set {}: impacts, pooled", set.name), &header, &body, markdown);
}

fn print_grid(title: &str, header: &[String], body: &[Vec<String>], markdown: bool) {
    if markdown {
        println!("**{title}**\n");
        println!("| {} |", header.join(" | "));
        println!("|{}|", header.iter().map(|_| "---").collect::<Vec<_>>().join("|"));
        for r in body {
            println!("| {} |", r.join(" | "));
        }
        println!();
        return;
    }
    let widths: Vec<usize> =
        (0..header.len()).map(|i| std::iter::once(&header[i]).chain(body.iter().map(|r| &r[i])).map(|s| s.len()).max().unwrap_or(0)).collect();
    println!("{title}");
    let line = |cells: &[String]| cells.iter().zip(&widths).map(|(c, w)| format!("{c:>w$}")).collect::<Vec<_>>().join("  ");
    println!("{}", line(header));
    for r in body {
        println!("{}", line(r));
    }
    println!();
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn print_csv(sets: &[Set]) {
    let mut header = vec!["set".to_string(), "bout".to_string()];
    header.extend(COLUMNS.iter().map(|c| c.0.to_string()));
    println!("{}", header.iter().map(|h| csv_cell(h)).collect::<Vec<_>>().join(","));
    for set in sets {
        for f in rows(set) {
            let mut cells = vec![csv_cell(&set.name), csv_cell(&f.name)];
            cells.extend(COLUMNS.iter().map(|c| csv_cell(&(c.1)(f))));
            println!("{}", cells.join(","));
        }
    }
}

fn write_plots(dir: &Path, sets: &[Set]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("--plots {}", dir.display()))?;
    for set in sets {
        for b in &set.bouts {
            let path = bout_chart_path(dir, &set.name, Path::new(&b.name));
            bout_chart(&path, &format!("set {}: {}", set.name, b.name), b.fps, &b.timeline)?;
        }
    }
    let pooled: Vec<(String, Vec<&Timeline>)> = sets.iter().map(|s| (s.name.clone(), s.bouts.iter().map(|b| &b.timeline).collect())).collect();
    pooled_chart(&dir.join("pooled.png"), &pooled)?;
    eprintln!("plots: {} charts in {}", sets.iter().map(|s| s.bouts.len()).sum::<usize>() + 1, dir.display());
    Ok(())
}

/// Runs `ringside study`: measures each set, writes the plots with `--plots`, prints the table (or JSON, CSV).
pub fn run(args: Args) -> Result<()> {
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        bail!("--fps must be in (0, 1000], got {}", args.fps);
    }
    let mut sets = vec![measure_set("A", &args.paths, &args)?];
    if !args.against.is_empty() {
        sets.push(measure_set("B", &args.against, &args)?);
    }
    if let Some(dir) = &args.plots {
        write_plots(dir, &sets)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&sets)?);
    } else if args.csv {
        print_csv(&sets);
    } else {
        print_table(&sets, args.markdown);
    }
    Ok(())
}
