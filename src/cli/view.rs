//! `ringside view BOUT [--out FILE.html]`: a bout as one self-contained HTML page (no network, no install):
//! both fighters' capsule bodies moving in 3D, contacts and hits marked, and the penetration, contact and
//! distance series beside it with a cursor. Open it in any browser; `#frame=N` opens it paused at frame N.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use ringside_motion::formats::atomic_write::write_file_atomically;
use ringside_physics::annotations::{DYNAMIC_COLUMNS, IMPACT_COLUMNS};
use ringside_physics::body::N_CAPSULES;
use ringside_physics::correction::Mode;
use ringside_physics::{BodyModel, PhysicsConfig};
use serde_json::json;

use crate::cli::physics::{run_bout, simulated};
use crate::input::{open, BvhOptions};

const TEMPLATE: &str = include_str!("view.html");
const PLACEHOLDER: &str = "/*BOUT_DATA*/null";

/// Arguments of `ringside view`.
#[derive(clap::Args)]
pub struct Args {
    /// A two-fighter bout (.npz, or a DuoBox .npy).
    pub bout: PathBuf,
    /// The page to write (default: the bout's path with .html).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
}

/// Millimetres as integers keep the page small; the viewer divides by 1000.
fn mm(v: f64) -> i64 {
    (v * 1000.0).round() as i64
}

/// The viewer page of the bout `args` names: the HTML template with the bout's capsules, contacts, hits and
/// series (detected on the stored poses, none moved) embedded as JSON.
pub fn page(args: &Args) -> Result<String> {
    let bout = open(&args.bout, &args.bvh)?.bout;
    if bout.fighters.len() != 2 {
        bail!("{}: the viewer needs a two-fighter bout; this one has {}", args.bout.display(), bout.fighters.len());
    }
    // The bout as stored: the physics only measures (detect), it does not move anyone.
    let config = PhysicsConfig { mode: Mode::Detect, touch_within_margin: simulated(&bout), ..PhysicsConfig::default() };
    let (_, _, summary) = run_bout(&bout, config, false).with_context(|| args.bout.display().to_string())?;
    let t = &summary.timeline;
    let n = summary.frames;
    let models = [BodyModel::from_pose(&bout.fighters[0].poses[0]), BodyModel::from_pose(&bout.fighters[1].poses[0])].map(Arc::new);
    let radii: Vec<Vec<i64>> = models.iter().map(|m| (0..N_CAPSULES).map(|i| mm(m.radius(i))).collect()).collect();
    let capsules: Vec<Vec<i64>> = (0..n)
        .map(|f| {
            let mut row = Vec::with_capacity(2 * N_CAPSULES * 6);
            for (k, m) in models.iter().enumerate() {
                for s in m.placed(&bout.fighters[k].poses[f]) {
                    row.extend([s.a.x, s.a.y, s.a.z, s.b.x, s.b.y, s.b.z].map(mm));
                }
            }
            row
        })
        .collect();
    let contacts: Vec<Vec<i64>> =
        t.contact_points.iter().map(|c| c.iter().flat_map(|(p, d)| [mm(p[0]), mm(p[1]), mm(p[2]), mm(*d)]).collect()).collect();
    let hits: Vec<serde_json::Value> = t
        .hit_points
        .iter()
        .enumerate()
        .flat_map(|(f, hs)| hs.iter().map(move |(a, p, n)| json!({"frame": f, "attacker": a, "point": p.map(mm), "normal": n.map(mm)})))
        .collect();
    let dynamic = dynamic_series(&bout, n);
    // The hits and blocks the bout scored as it ran (on the proposed poses, before the correction moved them
    // apart), when it recorded them; the header shows both, since re-detection on the stored poses finds fewer.
    // A block's row names the glove that was blocked (its attacker column); the block is its opponent's, as
    // `Block::defender` counts it (through the same `defender_of`).
    let scored = |key: &str, owner_of: fn(usize) -> usize| -> Option<[usize; 2]> {
        bout.arrays.get(key).filter(|h| h.ndim() == 2 && h.shape()[1] > 1).map(|h| {
            let mut n = [0usize; 2];
            for row in h.outer_iter() {
                if let Some(a) = [0usize, 1].into_iter().find(|&a| row[1] == a as f32) {
                    n[owner_of(a)] += 1;
                }
            }
            n
        })
    };
    let scored_hits = scored("hits", |attacker| attacker);
    let scored_blocks = scored("blocks", ringside_physics::defender_of);
    let names: Vec<String> = if bout.fighter_names.len() == 2 { bout.fighter_names.clone() } else { vec!["red".into(), "blue".into()] };
    let data = json!({
        "name": args.bout.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        "fps": bout.fps,
        "frames": n,
        "fighters": names,
        "radii_mm": radii,
        "capsules_mm": capsules,
        "contacts_mm": contacts,
        "hits": hits,
        "depth_cm": t.depth_m.iter().map(|d| (d * 1000.0).round() / 10.0).collect::<Vec<_>>(),
        "contact_count": t.contacts,
        "distance_m": t.root_distance_m.iter().map(|d| (d * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
        "dynamic": dynamic,
        "summary": {
            "hits": summary.hits,
            "scored_hits": scored_hits,
            "blocks": summary.blocks,
            "scored_blocks": scored_blocks,
            "penetrating_frames": summary.penetrating_frames_before,
            "max_depth_cm": 100.0 * summary.max_depth_before_m,
        },
    });
    // `</` inside a <script> would end it early; JSON never needs the raw sequence.
    let json = serde_json::to_string(&data)?.replace("</", "<\\/");
    Ok(TEMPLATE.replacen(PLACEHOLDER, &json, 1))
}

/// A simulated bout's series for the page (physics `dynamic`): each fighter's residual root force over body
/// weight and whether it is down, per stored frame, and the peak force of each hit (its frame, attacker).
/// `None` for a bout that was not simulated.
fn dynamic_series(bout: &ringside_motion::formats::bout::Bout, n: usize) -> Option<serde_json::Value> {
    let (rows, impacts) = (bout.arrays.get("dynamic")?, bout.arrays.get("impacts")?);
    if rows.ndim() != 2 || rows.shape()[1] != DYNAMIC_COLUMNS || impacts.ndim() != 2 || impacts.shape()[1] != IMPACT_COLUMNS {
        return None;
    }
    let first = ringside_physics::dynamic::summary::annotations_first_frame(bout);
    let (mut assist, mut down) = (vec![[0.0f64; 2]; n], vec![[0u8; 2]; n]);
    for r in 0..rows.shape()[0] {
        let Some(t) = (first + r < n).then_some(first + r) else { break };
        for f in 0..2 {
            assist[t][f] = (rows[[r, 7 * f + 2]] as f64 * 1000.0).round() / 1000.0;
            down[t][f] = (rows[[r, 7 * f + 6]] > 0.5) as u8;
        }
    }
    let forces: Vec<serde_json::Value> = (0..impacts.shape()[0])
        .map(|r| json!({"frame": impacts[[r, 0]] as usize, "attacker": impacts[[r, 1]] as usize, "force_n": impacts[[r, 4]].round()}))
        .collect();
    Some(json!({"assist_bw": assist, "down": down, "impacts": forces}))
}

/// Runs `ringside view`: writes the page to `--out` (default: the bout's path with `.html`).
pub fn run(args: Args) -> Result<()> {
    let html = page(&args)?;
    let out = args.out.clone().unwrap_or_else(|| args.bout.with_extension("html"));
    if out == args.bout {
        bail!("--out {}: would overwrite the bout itself", out.display());
    }
    write_file_atomically(&out, html.as_bytes())?;
    eprintln!("view: {} ({} KB); open it in a browser (#frame=N opens it paused at frame N)", out.display(), html.len() / 1024);
    Ok(())
}
