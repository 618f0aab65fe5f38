//! `ringside windows SRC... --out DIR`: the stretches of bouts around their punches, each written as a bout of
//! its own, for training a policy on what it did itself (self-imitation: the policy's own physics-corrected
//! bouts, kept where a punch landed, so that history and target come from the same motion). Each window names
//! in its metadata (`agents`) the fighters whose punches it holds: training takes only them as the agent, so
//! the policy imitates the punch and not the being hit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ndarray::{ArrayD, Axis};
use ringside_motion::formats::bout::Bout;
use ringside_motion::Clip;
use serde_json::json;

use super::study::collect;

/// A window shorter than this (cut by the bout's ends) is dropped: after training's 80/20 split it must still
/// hold the stage-2 window's 2 latents (8 frames) with room to spare.
pub const MIN_WINDOW_FRAMES: usize = 40;

/// `--around`: which punches a window is cut around.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Around {
    /// Punches that landed (the bout's `hits`).
    Hits,
    /// Punches that met a guard (`blocks`).
    Blocks,
    /// Both.
    Both,
}

/// Arguments of `ringside windows`.
#[derive(clap::Args)]
pub struct Args {
    /// Bouts with physics annotations (`ringside bout` or `ringside physics` output): files or folders.
    #[arg(required = true)]
    pub sources: Vec<PathBuf>,
    /// The folder the windows are written to (made when missing; an existing window file is never overwritten).
    #[arg(long)]
    pub out: PathBuf,
    /// Which punches a window is cut around.
    #[arg(long, value_enum, default_value = "hits")]
    pub around: Around,
    /// Frames kept before a punch's frame (at the bout's rate): the history that led to it.
    #[arg(long, default_value_t = 90)]
    pub before: usize,
    /// Frames kept after a punch's frame.
    #[arg(long, default_value_t = 30)]
    pub after: usize,
    /// Keep at most this many windows, spread evenly over all of them in file order (deterministic).
    #[arg(long)]
    pub max: Option<usize>,
    /// Train both fighters of a window as the agent, not only the puncher(s) (no `agents` in its metadata).
    #[arg(long)]
    pub both_agents: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One stretch of one bout, frames [first, end).
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// The bout it is cut from.
    pub source: PathBuf,
    /// Its first frame, in the source's numbering.
    pub first: usize,
    /// The frame after its last, in the source's numbering.
    pub end: usize,
    /// The punches' frames inside it, in the source's numbering.
    pub events: Vec<usize>,
    /// The fighters who threw them (sorted, no repeats).
    pub attackers: Vec<usize>,
}

/// One punch: its frame and the fighter who threw it (columns 0 and 1 of `hits` and `blocks`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Event {
    /// The frame of the punch, in the bout's numbering.
    pub frame: usize,
    /// The fighter who threw it (0 red, 1 blue).
    pub attacker: usize,
}

/// A bout's punches (`hits` and/or `blocks`), sorted and without repeats.
pub fn events(bout: &Bout, path: &Path, around: Around) -> Result<Vec<Event>> {
    let keys: &[&str] = match around {
        Around::Hits => &["hits"],
        Around::Blocks => &["blocks"],
        Around::Both => &["hits", "blocks"],
    };
    let mut out = Vec::new();
    for key in keys {
        let Some(table) = event_table(bout, path, key)? else {
            bail!(
                "{}: no `{key}` array: windows needs a bout with physics annotations \
                 (written by `ringside bout` or `ringside physics`)",
                path.display()
            );
        };
        for (row, ev) in table.axis_iter(Axis(0)).enumerate() {
            let (f, a) = (ev[0], ev[1]);
            if !f.is_finite() || f < 0.0 || f.fract() != 0.0 || f as usize >= bout.frames() {
                let frames = bout.frames();
                bail!("{}: `{key}` row {row}: frame {f} is not a frame of the bout's {frames}", path.display());
            }
            if !(a == 0.0 || a == 1.0) || a as usize >= bout.fighters.len() {
                let fighters = bout.fighters.len();
                bail!("{}: `{key}` row {row}: attacker {a} is not a fighter of the bout's {fighters}", path.display());
            }
            out.push(Event { frame: f as usize, attacker: a as usize });
        }
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// The bout's `key` event table (`hits` or `blocks`) when it has one, checked to be (N, C ≥ 2): frame, attacker, ….
pub fn event_table<'a>(bout: &'a Bout, path: &Path, key: &str) -> Result<Option<&'a ArrayD<f32>>> {
    let Some(table) = bout.arrays.get(key) else { return Ok(None) };
    if table.ndim() != 2 || (table.shape()[0] > 0 && table.shape()[1] < 2) {
        bail!("{}: `{key}` has shape {:?}, expected (N, 12) events", path.display(), table.shape());
    }
    Ok(Some(table))
}

/// The windows [e − before, e + after] around `events`, clipped to the bout, overlapping ones merged, those
/// shorter than [`MIN_WINDOW_FRAMES`] dropped.
pub fn windows_of(source: &Path, events: &[Event], frames: usize, before: usize, after: usize) -> Vec<Window> {
    let mut out: Vec<Window> = Vec::new();
    for e in events {
        let (first, end) = (e.frame.saturating_sub(before), (e.frame + after + 1).min(frames));
        match out.last_mut() {
            Some(w) if first <= w.end => {
                w.end = w.end.max(end);
                w.events.push(e.frame);
                if !w.attackers.contains(&e.attacker) {
                    w.attackers.push(e.attacker);
                    w.attackers.sort_unstable();
                }
            }
            _ => out.push(Window {
                source: source.to_path_buf(),
                first,
                end,
                events: vec![e.frame],
                attackers: vec![e.attacker],
            }),
        }
    }
    out.retain(|w| w.end - w.first >= MIN_WINDOW_FRAMES);
    out
}

/// `max` of `all`, spread evenly (the i-th kept is ⌊i·n/max⌋), in their order; all of them when there are fewer.
pub fn spread<T: Clone>(all: &[T], max: Option<usize>) -> Vec<T> {
    match max {
        Some(m) if m < all.len() => (0..m).map(|i| all[i * all.len() / m].clone()).collect(),
        _ => all.to_vec(),
    }
}

/// The window as a bout: its poses, its punches (frames renumbered from 0), where it came from and, unless
/// `both_agents`, the fighters training takes as the agent (`agents`, the punchers).
pub fn cut(bout: &Bout, w: &Window, both_agents: bool) -> Bout {
    let fighters = bout
        .fighters
        .iter()
        .map(|c| Clip { fps: c.fps, poses: c.poses[w.first..w.end].to_vec() })
        .collect();
    let mut arrays = BTreeMap::new();
    for key in ["hits", "blocks"] {
        if let Some(table) = bout.arrays.get(key) {
            arrays.insert(key.to_string(), events_inside(table, w.first, w.end));
        }
    }
    let mut metadata = json!({
        "window_of": w.source.display().to_string(),
        "first_frame": w.first,
        "frames": w.end - w.first,
        "source_metadata": bout.metadata,
    });
    if !both_agents {
        metadata["agents"] = json!(w.attackers);
    }
    let fighter_names = bout.fighter_names.clone();
    Bout { fps: bout.fps, fighters, fighter_names, arrays, int_arrays: BTreeMap::new(), metadata }
}

/// The rows of an (N, C) event table ([`event_table`]) whose frame lies in [first, end), the frame made relative
/// to `first`.
fn events_inside(table: &ArrayD<f32>, first: usize, end: usize) -> ArrayD<f32> {
    let frames = first as f32..end as f32;
    let rows: Vec<usize> = (0..table.shape()[0]).filter(|&i| frames.contains(&table[[i, 0]])).collect();
    let mut inside = table.select(Axis(0), &rows);
    if !rows.is_empty() {
        inside.index_axis_mut(Axis(1), 0).mapv_inplace(|f| f - first as f32);
    }
    inside
}

/// Runs `ringside windows`: cuts the windows of every source, keeps at most `--max`, writes each as a bout
/// under `--out` (refusing before any write if a file would be overwritten).
pub fn run(args: Args) -> Result<()> {
    let files = collect(&args.sources)?;
    let mut all = Vec::new();
    let mut punches = 0;
    let mut fps = None;
    for f in &files {
        let bout = Bout::read(f)?;
        fps.get_or_insert(bout.fps);
        // `cut` copies both tables whichever `--around` is: both are checked before anything is written.
        for key in ["hits", "blocks"] {
            event_table(&bout, f, key)?;
        }
        let ev = events(&bout, f, args.around)?;
        punches += ev.len();
        all.extend(windows_of(f, &ev, bout.frames(), args.before, args.after));
    }
    let kept = spread(&all, args.max);
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}: cannot make the folder", args.out.display()))?;
    let names: Vec<PathBuf> = kept.iter().map(|w| window_path(&args.out, w)).collect();
    let mut seen = std::collections::BTreeSet::new();
    if let Some(twice) = names.iter().find(|p| !seen.insert(*p)) {
        let why = "two windows would be written there (sources with the same file name in different folders)";
        bail!("{}: {why}", twice.display());
    }
    if let Some(taken) = names.iter().find(|p| p.exists()) {
        bail!("{}: already exists; windows never overwrites (choose another --out or remove it)", taken.display());
    }
    let mut source: Option<(PathBuf, Bout)> = None;
    let mut frames = 0;
    for (w, path) in kept.iter().zip(&names) {
        if source.as_ref().is_none_or(|(p, _)| *p != w.source) {
            source = Some((w.source.clone(), Bout::read(&w.source)?));
        }
        let bout = &source.as_ref().expect("read above").1;
        cut(bout, w, args.both_agents).write(path)?;
        frames += w.end - w.first;
    }
    let summary = json!({
        "bouts": files.len(),
        "punches": punches,
        "windows": all.len(),
        "written": kept.len(),
        "frames_written": frames,
        "out": args.out.display().to_string(),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{} bout(s), {punches} punch(es), {} window(s); wrote {} ({frames} frames, {:.0} s) to {}",
            files.len(),
            all.len(),
            kept.len(),
            frames as f64 / fps.unwrap_or(30.0),
            args.out.display()
        );
    }
    Ok(())
}

/// `OUT/<source stem>_<first frame>.npz`.
fn window_path(out: &Path, w: &Window) -> PathBuf {
    let stem = w.source.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "bout".into());
    out.join(format!("{stem}_{:05}.npz", w.first))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ringside_motion::Pose;

    /// Two fighters sliding along x; `hits` and `blocks` as (frame, attacker) rows of the 12 columns.
    fn bout(frames: usize, hits: &[(f32, f32)], blocks: &[(f32, f32)]) -> Bout {
        let clip = |dx: f64| Clip {
            fps: 30.0,
            poses: (0..frames)
                .map(|t| {
                    let mut p = Pose::default();
                    for (j, q) in p.positions.iter_mut().enumerate() {
                        *q = glam::DVec3::new(dx + t as f64 * 0.001, 0.05 * j as f64, 0.0);
                    }
                    p
                })
                .collect(),
        };
        let table = |ev: &[(f32, f32)]| {
            ndarray::Array2::from_shape_fn((ev.len(), 12), |(i, j)| match j {
                0 => ev[i].0,
                1 => ev[i].1,
                _ => j as f32,
            })
            .into_dyn()
        };
        let mut b = Bout::single(clip(0.0));
        b.fighters.push(clip(1.0));
        b.fighter_names.push("blue".into());
        b.arrays.insert("hits".into(), table(hits));
        b.arrays.insert("blocks".into(), table(blocks));
        b
    }

    fn ev(frame: usize, attacker: usize) -> Event {
        Event { frame, attacker }
    }

    #[test]
    fn windows_merge_overlaps_clip_to_the_bout_and_drop_short_ones() {
        let p = Path::new("b.npz");
        let w = windows_of(p, &[ev(100, 1), ev(150, 0), ev(400, 1), ev(590, 0)], 600, 90, 30);
        let spans: Vec<_> = w.iter().map(|w| (w.first, w.end, w.events.clone(), w.attackers.clone())).collect();
        // 100 and 150 overlap (both fighters punched in it); 590's window is cut at the end (500..600) and kept.
        assert_eq!(
            spans,
            vec![(10, 181, vec![100, 150], vec![0, 1]), (310, 431, vec![400], vec![1]), (500, 600, vec![590], vec![0])]
        );
        // At the start: 5 − 90 clips to 0, 0..36 is shorter than the minimum.
        assert!(windows_of(p, &[ev(5, 0)], 600, 90, 30).is_empty());
        assert_eq!(windows_of(p, &[ev(5, 0)], 600, 90, 40)[0].end, 46);
    }

    #[test]
    fn events_come_from_the_chosen_tables_and_bad_rows_are_refused() {
        let b = bout(300, &[(20.0, 0.0), (20.0, 0.0), (200.0, 1.0)], &[(100.0, 1.0)]);
        let p = Path::new("x.npz");
        assert_eq!(events(&b, p, Around::Hits).unwrap(), vec![ev(20, 0), ev(200, 1)]);
        assert_eq!(events(&b, p, Around::Blocks).unwrap(), vec![ev(100, 1)]);
        assert_eq!(events(&b, p, Around::Both).unwrap(), vec![ev(20, 0), ev(100, 1), ev(200, 1)]);
        let e = events(&bout(300, &[(300.0, 0.0)], &[]), p, Around::Hits).unwrap_err().to_string();
        assert!(e.contains("x.npz") && e.contains("`hits` row 0") && e.contains("300"), "{e}");
        assert!(events(&bout(300, &[(f32::NAN, 0.0)], &[]), p, Around::Hits).is_err());
        let e = events(&bout(300, &[], &[(10.0, 2.0)]), p, Around::Blocks).unwrap_err().to_string();
        assert!(e.contains("`blocks` row 0") && e.contains("attacker 2"), "{e}");
        let mut flat = bout(300, &[(20.0, 0.0)], &[]);
        flat.arrays.insert("blocks".into(), ndarray::Array1::<f32>::zeros(3).into_dyn());
        let e = event_table(&flat, p, "blocks").unwrap_err().to_string();
        assert!(e.contains("`blocks` has shape [3]"), "{e}");
        let mut none = bout(300, &[], &[]);
        none.arrays.clear();
        let e = events(&none, p, Around::Hits).unwrap_err().to_string();
        assert!(e.contains("no `hits` array"), "{e}");
    }

    #[test]
    fn spread_keeps_the_asked_number_evenly() {
        let all: Vec<usize> = (0..10).collect();
        assert_eq!(spread(&all, Some(4)), vec![0, 2, 5, 7]);
        assert_eq!(spread(&all, Some(10)), all);
        assert_eq!(spread(&all, None), all);
        assert_eq!(spread(&all, Some(0)), Vec::<usize>::new());
    }

    #[test]
    fn a_cut_window_is_the_source_slice_its_events_renumbered_and_its_punchers_the_agents() {
        let b = bout(600, &[(100.0, 1.0), (150.0, 1.0), (400.0, 0.0)], &[(120.0, 0.0), (500.0, 1.0)]);
        let w = &windows_of(Path::new("src.npz"), &[ev(100, 1), ev(150, 1)], 600, 90, 30)[0];
        let c = cut(&b, w, false);
        assert_eq!(c.frames(), 171);
        for f in 0..2 {
            assert_eq!(c.fighters[f].poses[..], b.fighters[f].poses[10..181]);
        }
        let frames = |k: &str| c.arrays[k].axis_iter(Axis(0)).map(|r| r[0]).collect::<Vec<_>>();
        assert_eq!(frames("hits"), vec![90.0, 140.0]);
        assert_eq!(frames("blocks"), vec![110.0]);
        assert_eq!(c.arrays["hits"].shape(), &[2, 12]);
        assert_eq!(c.metadata["first_frame"], 10);
        assert_eq!(c.metadata["agents"], json!([1]));
        assert!(cut(&b, w, true).metadata.get("agents").is_none());
    }

    #[test]
    fn run_writes_readable_windows_and_never_overwrites() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("bout_7.npz");
        bout(600, &[(100.0, 0.0), (400.0, 1.0)], &[]).write(&src).unwrap();
        let out = dir.path().join("w");
        let args = |max| Args {
            sources: vec![src.clone()],
            out: out.clone(),
            around: Around::Hits,
            before: 90,
            after: 30,
            max,
            both_agents: false,
            json: true,
        };
        run(args(None)).unwrap();
        let mut names: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect();
        names.sort();
        assert_eq!(names, vec!["bout_7_00010.npz", "bout_7_00310.npz"]);
        let back = Bout::read(out.join("bout_7_00310.npz")).unwrap();
        assert_eq!(back.frames(), 121);
        assert_eq!(back.fighters.len(), 2);
        assert_eq!(back.metadata["agents"], json!([1]));
        let before = std::fs::read(out.join("bout_7_00010.npz")).unwrap();
        let e = run(args(Some(1))).unwrap_err().to_string();
        assert!(e.contains("bout_7_00010.npz") && e.contains("never overwrites"), "{e}");
        assert_eq!(std::fs::read(out.join("bout_7_00010.npz")).unwrap(), before);
        // Two sources of the same name would write the same window file: refused before anything is written.
        let other = dir.path().join("other");
        std::fs::create_dir(&other).unwrap();
        std::fs::copy(&src, other.join("bout_7.npz")).unwrap();
        let fresh = dir.path().join("w2");
        let e = run(Args { sources: vec![src.clone(), other.join("bout_7.npz")], out: fresh.clone(), ..args(None) })
            .unwrap_err()
            .to_string();
        assert!(e.contains("bout_7_00010.npz") && e.contains("two windows"), "{e}");
        assert_eq!(std::fs::read_dir(&fresh).unwrap().count(), 0);
    }
}
