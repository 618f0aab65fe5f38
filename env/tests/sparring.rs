//! The synthetic sparring generator on the real capture: determinism, constraints, labels.

use std::path::PathBuf;
use std::sync::OnceLock;

use ringside_env::sparring::generator::{generate, BoutOptions, ContactModel};
use ringside_env::sparring::labels::{Action, LabelFile};
use ringside_env::sparring::library::{labels_path, load_capture, Library};
use ringside_env::sparring::stats::Stats;
use ringside_env::sparring::{MIN_ROOT_DISTANCE_M, RING_HALF_M};
use ringside_motion::formats::bout::Bout;

fn capture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/mocap/Boxing_Toes.bvh")
}

fn library() -> &'static Library {
    static LIB: OnceLock<Library> = OnceLock::new();
    LIB.get_or_init(|| {
        let bvh = capture_path();
        Library::load(&bvh, &labels_path(&bvh)).expect("the library builds from the capture")
    })
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let lib = library();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.npz"), dir.path().join("b.npz"));
    generate(lib, &BoutOptions::new(8.0, 42)).write(&a).unwrap();
    generate(lib, &BoutOptions::new(8.0, 42)).write(&b).unwrap();
    let (x, y) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(x.len() > 10_000);
    assert!(x == y, "two bouts with seed 42 differ");
}

#[test]
fn different_seeds_give_different_bouts() {
    let lib = library();
    let a = generate(lib, &BoutOptions::new(5.0, 1));
    let b = generate(lib, &BoutOptions::new(5.0, 2));
    assert_eq!(a.frames(), b.frames());
    let t = a.frames() - 1;
    let moved = (a.fighters[0][t].positions[0] - b.fighters[0][t].positions[0]).length();
    assert!(
        moved > 1e-3 || a.labels != b.labels,
        "seeds 1 and 2 made the same bout"
    );
    assert_ne!(a.labels, b.labels);
}

#[test]
fn a_short_bout_keeps_ring_and_distance() {
    let lib = library();
    for seed in [3u64, 4] {
        for contacts in [ContactModel::Physics, ContactModel::Geometric] {
            let bout = generate(
                lib,
                &BoutOptions {
                    contacts,
                    ..BoutOptions::new(15.0, seed)
                },
            );
            assert_eq!(bout.frames(), 450);
            for t in 0..bout.frames() {
                let r: Vec<_> = (0..2).map(|i| bout.fighters[i][t].positions[0]).collect();
                for p in &r {
                    assert!(
                        p.x.abs() <= RING_HALF_M && p.z.abs() <= RING_HALF_M,
                        "seed {seed} frame {t}: root {p:?} outside"
                    );
                    assert!(p.is_finite());
                }
                let d = ((r[0].x - r[1].x).powi(2) + (r[0].z - r[1].z).powi(2)).sqrt();
                assert!(
                    d >= MIN_ROOT_DISTANCE_M,
                    "seed {seed} frame {t}: roots {d:.3} m apart"
                );
            }
            // The fighters face each other most of the time and the statistics are finite.
            let mut stats = Stats::new();
            stats.add(&bout);
            let fig = stats.figures();
            assert!(fig.ro_percent < 50.0, "{fig:?}");
            assert!(fig.fs_cm_per_frame.is_finite() && fig.jitter.is_finite());
        }
    }
}

#[test]
fn off_centre_starts_begin_near_the_ropes_and_come_back_inside() {
    let lib = library();
    let mut farthest_start: f64 = 0.0;
    for seed in 0..12u64 {
        let opts = BoutOptions { start_offset_m: 1.3, ..BoutOptions::new(6.0, seed) };
        let bout = generate(lib, &opts);
        let centred = generate(lib, &BoutOptions::new(6.0, seed));
        let edge = |p: glam::DVec3| p.x.abs().max(p.z.abs());
        let start = (0..2).map(|i| edge(bout.fighters[i][0].positions[0])).fold(0.0, f64::max);
        let centred_start = (0..2).map(|i| edge(centred.fighters[i][0].positions[0])).fold(0.0, f64::max);
        assert!(centred_start <= 0.9 + 1e-9, "seed {seed}: a centred start {centred_start:.2} m from the centre line");
        farthest_start = farthest_start.max(start);
        for t in 0..bout.frames() {
            for i in 0..2 {
                let p = bout.fighters[i][t].positions[0];
                assert!(edge(p) <= RING_HALF_M, "seed {seed} frame {t}: root {p:?} outside the ring");
            }
        }
    }
    // Some starts are far beyond the centred ones (the midpoint is drawn from a 2.6 m square).
    assert!(farthest_start > 1.5, "farthest start {farthest_start:.2} m");
}

#[test]
fn the_bout_file_has_labels_for_both_fighters() {
    let lib = library();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bout.npz");
    let bout = generate(lib, &BoutOptions::new(10.0, 7));
    bout.write(&path).unwrap();
    let back = Bout::read(&path).unwrap();
    assert_eq!(back.fighters.len(), 2);
    assert_eq!(back.fighter_names, vec!["red", "blue"]);
    assert_eq!(back.fps, 30.0);
    let labels = &back.int_arrays["action_labels"];
    assert_eq!(labels.shape(), &[2, 300]);
    assert!(labels.iter().all(|&v| Action::from_id(v).is_some()));
    let names: Vec<String> =
        serde_json::from_value(back.metadata["action_label_names"].clone()).unwrap();
    assert_eq!(names, Action::names());
    assert_eq!(back.metadata["seed"], 7);
    assert_eq!(back.int_arrays["action_onsets"].shape(), &[2, 300]);
    // Both fighters do more than stand in guard in 10 s.
    for f in 0..2 {
        let kinds: std::collections::BTreeSet<i32> = (0..300).map(|t| labels[[f, t]]).collect();
        assert!(kinds.len() >= 3, "fighter {f}: {kinds:?}");
    }
}

#[test]
fn labels_are_cut_from_valid_ranges() {
    let capture = load_capture(&capture_path()).unwrap();
    let labels = LabelFile::read(&labels_path(&capture_path())).unwrap();
    labels
        .validate(capture.len(), capture.fps, "labels")
        .unwrap();
    for s in &labels.segments {
        assert!(s.start < s.end && s.end <= capture.len(), "{s:?}");
        let action = Action::from_name(&s.label).unwrap();
        if action.is_attack() {
            let apex = s.apex.unwrap();
            assert!(s.start < apex && apex < s.end);
        }
        // Standing actions are cut where the capture stands: hips above 0.6 m.
        if !matches!(action, Action::Down | Action::GetUp) {
            for t in s.start..s.end {
                assert!(
                    capture.poses[t].positions[0].y > 0.6,
                    "{} at frame {t}",
                    s.label
                );
            }
        }
    }
    let lib = library();
    // Both stances, every labelled segment once each.
    assert_eq!(lib.clips.len(), 2 * labels.segments.len());
    for clip in &lib.clips {
        assert!(clip.source.1 <= capture.len() && !clip.is_empty());
        if let Some(apex) = clip.apex {
            assert!(apex < clip.len());
        }
    }
    // The mirrored library is the other stance and punches with the other hand.
    let jab: Vec<_> = lib
        .clips
        .iter()
        .filter(|c| c.action == Action::Jab)
        .collect();
    assert_ne!(jab[0].stance, jab[jab.len() - 1].stance);
    assert_ne!(jab[0].hand, jab[jab.len() - 1].hand);
    assert!((lib.opponent_bearing[0] + lib.opponent_bearing[1]).abs() < 1e-9);
}

#[test]
#[allow(clippy::type_complexity)]
fn bad_label_files_are_rejected() {
    let capture = load_capture(&capture_path()).unwrap();
    let good = std::fs::read_to_string(labels_path(&capture_path())).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&good).unwrap();
    let cases: Vec<(&str, Box<dyn Fn(&mut serde_json::Value)>)> = vec![
        (
            "past the end",
            Box::new(|v| v["segments"][0]["end"] = 4000.into()),
        ),
        (
            "empty",
            Box::new(|v| v["segments"][0]["end"] = v["segments"][0]["start"].clone()),
        ),
        (
            "unknown label",
            Box::new(|v| v["segments"][0]["label"] = "haymaker".into()),
        ),
        (
            "punch without apex",
            Box::new(|v| {
                let segs = v["segments"].as_array_mut().unwrap();
                let jab = segs.iter_mut().find(|s| s["label"] == "jab").unwrap();
                jab.as_object_mut().unwrap().remove("apex");
            }),
        ),
        (
            "apex outside",
            Box::new(|v| {
                let segs = v["segments"].as_array_mut().unwrap();
                let jab = segs.iter_mut().find(|s| s["label"] == "jab").unwrap();
                jab["apex"] = 10.into();
            }),
        ),
    ];
    for (what, edit) in cases {
        let mut v = value.clone();
        edit(&mut v);
        let file: LabelFile = serde_json::from_value(v).unwrap();
        assert!(
            file.validate(capture.len(), capture.fps, "labels").is_err(),
            "{what} accepted"
        );
    }
    value["fps"] = 120.into();
    let file: LabelFile = serde_json::from_value(value).unwrap();
    assert!(file.validate(capture.len(), capture.fps, "labels").is_err());
}
