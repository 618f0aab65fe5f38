//! The PNG charts of `ringside study --plots DIR`: per bout, penetration depth and volume, contacts, hits and
//! root distance over time; per study, the distributions of penetration depth and root distance of each set.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::cli::physics::Timeline;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const SET_COLORS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40)];

fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is known to parse (a test draws with it), so a failure here is a broken build.
        register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| ()).expect("the bundled DejaVu Sans parses");
    });
}

fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow!("{}: drawing the plot: {e}", path.display())
}

fn upper(values: impl Iterator<Item = f64>) -> f64 {
    let m = values.fold(0.0, f64::max);
    if m > 0.0 {
        m * 1.05
    } else {
        1.0
    }
}

/// One bout's time series, four panels stacked, time in seconds.
pub fn bout_chart(path: &Path, title: &str, fps: f64, t: &Timeline) -> Result<()> {
    fonts();
    let e = err(path);
    let root = BitMapBackend::new(path, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(&e)?;
    let panels = root.split_evenly((4, 1));
    let n = t.depth_m.len();
    let secs = |i: usize| i as f64 / fps;
    let t_max = secs(n.max(2) - 1);

    let depth: Vec<(f64, f64)> = t.depth_m.iter().enumerate().map(|(i, d)| (secs(i), 100.0 * d)).collect();
    line_panel(&panels[0], "deepest capsule penetration (cm)", t_max, &[(depth, SET_COLORS[0])], &e)?;
    if t.volume_cm3.len() == n {
        let vol: Vec<(f64, f64)> = t.volume_cm3.iter().enumerate().map(|(i, v)| (secs(i), *v)).collect();
        line_panel(&panels[1], "penetration volume, prisms of 5 cm (cm³)", t_max, &[(vol, SET_COLORS[1])], &e)?;
    }
    let contacts: Vec<(f64, f64)> = t.contacts.iter().enumerate().map(|(i, c)| (secs(i), *c as f64)).collect();
    line_panel(&panels[2], "capsule pairs in contact; hits landed (red ▲, blue ×)", t_max, &[(contacts, RGBColor(90, 90, 90))], &e)?;
    // The hits as markers on the contacts panel's time axis, drawn in their own chart above it.
    {
        let y_max = upper(t.contacts.iter().map(|c| *c as f64));
        let mut chart = ChartBuilder::on(&panels[2])
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .caption(" ", ("sans-serif", 16))
            .build_cartesian_2d(0.0..t_max, 0.0..y_max)
            .map_err(&e)?;
        for (fighter, color) in [(0usize, RED), (1usize, BLUE)] {
            let marks = t.hits.iter().enumerate().filter(|(_, h)| h[fighter] > 0).map(|(i, _)| (secs(i), y_max * 0.9));
            if fighter == 0 {
                chart.draw_series(marks.map(|p| TriangleMarker::new(p, 7, color.filled()))).map_err(&e)?;
            } else {
                chart.draw_series(marks.map(|p| Cross::new(p, 6, color.stroke_width(2)))).map_err(&e)?;
            }
        }
    }
    let dist: Vec<(f64, f64)> = t.root_distance_m.iter().enumerate().map(|(i, d)| (secs(i), *d)).collect();
    line_panel(&panels[3], "distance between the roots (m); time (s)", t_max, &[(dist, SET_COLORS[0])], &e)?;
    root.present().map_err(&e)?;
    Ok(())
}

type Series = (Vec<(f64, f64)>, RGBColor);

fn line_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    x_max: f64,
    series: &[Series],
    e: &impl Fn(DrawingAreaErrorKind<DB::ErrorType>) -> anyhow::Error,
) -> Result<()> {
    let y_max = upper(series.iter().flat_map(|s| s.0.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .caption(caption, ("sans-serif", 16))
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(e)?;
    chart.configure_mesh().light_line_style(WHITE).label_style(("sans-serif", 13)).draw().map_err(e)?;
    for (points, color) in series {
        chart.draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2))).map_err(e)?;
    }
    Ok(())
}

/// A histogram as a step line of fractions, `bins` equal bins over [0, hi].
fn histogram(values: &[f64], hi: f64, bins: usize) -> Vec<(f64, f64)> {
    let mut counts = vec![0usize; bins];
    for v in values {
        let k = ((v / hi) * bins as f64).floor().clamp(0.0, (bins - 1) as f64) as usize;
        counts[k] += 1;
    }
    let total = values.len().max(1) as f64;
    let w = hi / bins as f64;
    let mut out = Vec::with_capacity(2 * bins + 2);
    out.push((0.0, 0.0));
    for (k, c) in counts.iter().enumerate() {
        let f = *c as f64 / total;
        out.push((k as f64 * w, f));
        out.push(((k + 1) as f64 * w, f));
    }
    out.push((hi, 0.0));
    out
}

/// The distributions of each set: penetration depth over its penetrating frames, root distance over all.
pub fn pooled_chart(path: &Path, sets: &[(String, Vec<&Timeline>)]) -> Result<()> {
    fonts();
    let e = err(path);
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let names: Vec<String> = sets.iter().zip(["blue", "red"]).map(|(s, c)| format!("set {} ({c})", s.0)).collect();
    let root = root.titled(&format!("pooled distributions: {}", names.join(" vs ")), ("sans-serif", 20)).map_err(&e)?;
    let panels = root.split_evenly((2, 1));
    let depths: Vec<Vec<f64>> =
        sets.iter().map(|s| s.1.iter().flat_map(|t| t.depth_m.iter().filter(|d| **d > 0.0).map(|d| 100.0 * d)).collect()).collect();
    let dists: Vec<Vec<f64>> = sets.iter().map(|s| s.1.iter().flat_map(|t| t.root_distance_m.iter().copied()).collect()).collect();
    for (panel, values, caption) in [
        (&panels[0], &depths, "deepest capsule penetration of penetrating frames (cm): fraction of frames"),
        (&panels[1], &dists, "distance between the roots (m): fraction of frames"),
    ] {
        let hi = upper(values.iter().flatten().copied());
        let series: Vec<Series> = values.iter().zip(SET_COLORS).map(|(v, c)| (histogram(v, hi, 40), c)).collect();
        line_panel(panel, caption, hi, &series, &e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// The file a bout's chart goes to: its set and file stem, made safe for a file name.
pub fn bout_chart_path(dir: &Path, set: &str, bout: &Path) -> PathBuf {
    let stem = bout.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "bout".into());
    let safe: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    dir.join(format!("{set}_{safe}.png"))
}
