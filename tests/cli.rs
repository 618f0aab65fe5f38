//! End-to-end tests of the `ringside` command line: the real capture, conversions, and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ringside(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ringside")).args(args).output().expect("the CLI runs")
}

fn capture() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/assets/mocap/Boxing_Toes.bvh").to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failing run: exit code 1, a message on stderr containing every `needle`, and no panic.
fn assert_clean_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "stderr: {err}");
    assert!(!err.contains("panicked"), "a panic reached the user: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

#[test]
fn inspect_reports_the_real_capture() {
    let o = ringside(&["inspect", &capture(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fps"], 100.0);
    assert_eq!(v["frames"], 3069);
    assert_eq!(v["joints"], 21);
    assert_eq!(v["source_joints"], 21);
    assert_eq!(v["joint_map"], "boxing_toes");
    let mapping = v["mapping"].as_array().unwrap();
    assert_eq!(mapping.len(), 21);
    assert_eq!(mapping[5]["target"], "LeftShoulder");
    assert_eq!(mapping[5]["source"], "LeftCollar");
}

#[test]
fn convert_bvh_to_npz_to_bvh_resampled_and_back() {
    let dir = tempfile::tempdir().unwrap();
    let npz = dir.path().join("capture.npz");
    let bvh30 = dir.path().join("capture30.bvh");
    let o = ringside(&["convert", &capture(), npz.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ringside(&["convert", npz.to_str().unwrap(), bvh30.to_str().unwrap(), "--fps", "30"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ringside(&["inspect", bvh30.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 921);
    assert!((v["fps"].as_f64().unwrap() - 30.0).abs() < 1e-6);
    assert_eq!(v["joint_map"], "optical_mocap");
    // Two single-fighter inputs make a two-fighter bout; a BVH from it needs --fighter.
    let duo = dir.path().join("duo.npz");
    let o = ringside(&["convert", &capture(), bvh30.to_str().unwrap(), duo.to_str().unwrap()]);
    assert_clean_error(&o, &["fps differs"]);
    let o = ringside(&["convert", npz.to_str().unwrap(), npz.to_str().unwrap(), duo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let one = dir.path().join("one.bvh");
    assert_clean_error(&ringside(&["convert", duo.to_str().unwrap(), one.to_str().unwrap()]), &["--fighter"]);
    let o = ringside(&["convert", duo.to_str().unwrap(), one.to_str().unwrap(), "--fighter", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ringside(&["report", duo.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // A fighter and an identical copy face the same way on every frame: RO is 100%.
    assert_eq!(v["root_orient"], 1.0);
}

/// Writes a copy of the first `frames` frame lines of the capture with one line edited.
fn damaged_capture(dir: &Path, name: &str, edit: impl Fn(&mut Vec<String>)) -> PathBuf {
    let text = std::fs::read_to_string(capture()).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    edit(&mut lines);
    let p = dir.join(name);
    std::fs::write(&p, lines.join("\n")).unwrap();
    p
}

fn first_frame_line(lines: &[String]) -> usize {
    lines.iter().position(|l| l.starts_with("Frame Time")).unwrap() + 1
}

#[test]
fn bad_bvh_input_names_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let truncated = damaged_capture(dir.path(), "truncated.bvh", |l| {
        let n = first_frame_line(l) + 10;
        l.truncate(n);
    });
    let o = ringside(&["inspect", truncated.to_str().unwrap()]);
    assert_clean_error(&o, &["truncated.bvh"]);

    let non_numeric = damaged_capture(dir.path(), "word.bvh", |l| {
        let i = first_frame_line(l) + 2;
        l[i] = l[i].replacen(' ', " jab ", 1);
    });
    let o = ringside(&["inspect", non_numeric.to_str().unwrap()]);
    let line = |p: &PathBuf| {
        let t = std::fs::read_to_string(p).unwrap();
        t.lines().position(|l| l.contains("jab") || l.contains("nan")).unwrap() + 1
    };
    assert_clean_error(&o, &["word.bvh", &format!(":{}", line(&non_numeric)), "jab"]);

    let nan = damaged_capture(dir.path(), "nan.bvh", |l| {
        let i = first_frame_line(l) + 5;
        l[i] = l[i].replacen(' ', " nan ", 1);
    });
    let o = ringside(&["inspect", nan.to_str().unwrap()]);
    assert_clean_error(&o, &["nan.bvh", &format!(":{}", line(&nan))]);

    let channels = damaged_capture(dir.path(), "channels.bvh", |l| {
        let i = l.iter().position(|x| x.contains("CHANNELS 3")).unwrap();
        l[i] = l[i].replace("CHANNELS 3", "CHANNELS 4");
    });
    let o = ringside(&["inspect", channels.to_str().unwrap()]);
    assert_clean_error(&o, &["channels.bvh"]);

    let o = ringside(&["inspect", dir.path().join("missing.bvh").to_str().unwrap()]);
    assert_clean_error(&o, &["missing.bvh"]);
}

#[test]
fn bad_npz_and_unknown_formats_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"not a zip").unwrap();
    assert_clean_error(&ringside(&["inspect", junk.to_str().unwrap()]), &["junk.npz"]);
    let txt = dir.path().join("motion.txt");
    std::fs::write(&txt, b"").unwrap();
    assert_clean_error(&ringside(&["inspect", txt.to_str().unwrap()]), &["motion.txt", "unknown format"]);
    // A failed conversion leaves an existing output untouched.
    let out = dir.path().join("out.npz");
    std::fs::write(&out, b"precious").unwrap();
    assert_clean_error(&ringside(&["convert", junk.to_str().unwrap(), out.to_str().unwrap()]), &["junk.npz"]);
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    assert_clean_error(&ringside(&["convert", &capture(), out.to_str().unwrap(), "--fps=-3"]), &["-3"]);
}

#[test]
fn bout_with_resolve_penetrates_less_than_with_physics_off() {
    let dir = tempfile::tempdir().unwrap();
    // Seeds whose policy fighters meet within the 400 frames from a close start (not all do: with the default
    // model of stop 45, seeds 0 and 3 barely touch).
    for seed in ["2", "4"] {
        let mut measured = Vec::new();
        for mode in ["off", "resolve"] {
            let out = dir.path().join(format!("bout_{mode}_{seed}.npz"));
            let o = ringside(&["bout", "--physics", mode, "--frames", "400", "--seed", seed, "--start-distance", "0.6", "--out", out.to_str().unwrap(), "--json"]);
            assert!(o.status.success(), "{}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["frames"], 401);
            measured.push((v["frames_over_tolerance"].as_u64().unwrap(), v["penetration_volume_cm3_mean"].as_f64().unwrap()));
            // Rigid bodies through the coupled loop: no bone of either fighter off by more than 1 mm.
            assert_eq!(v["frames_with_a_bone_over_1mm"], 0, "seed {seed} {mode}: {v}");
            assert!(v["max_bone_deviation_mm"].as_f64().unwrap() <= 1.0, "seed {seed} {mode}: {v}");
        }
        let (off, resolve) = (measured[0], measured[1]);
        assert!(off.0 > 0 && off.1 > 0.0, "seed {seed}: the uncorrected bout must penetrate: {off:?}");
        assert_eq!(resolve.0, 0, "seed {seed}: resolve leaves no frame over the tolerance");
        assert!(resolve.1 < off.1, "seed {seed}: volume {resolve:?} vs {off:?}");
    }
}

#[test]
fn bout_defaults_to_the_policy_on_both_fighters_and_other_controllers_stay_selectable() {
    let dir = tempfile::tempdir().unwrap();
    for (args, expect) in [
        (vec![], ["policy", "policy"]),
        (vec!["--red", "scripted", "--blue", "scripted"], ["scripted", "scripted"]),
        (vec!["--red", "replay", "--blue", "replay"], ["replay", "replay"]),
        (vec!["--red", "scripted", "--blue", "replay"], ["scripted", "replay"]),
    ] {
        let out = dir.path().join("bout.npz");
        let mut a = vec!["bout", "--frames", "60", "--seed", "3", "--out", out.to_str().unwrap(), "--json"];
        a.extend(args.iter().copied());
        let o = ringside(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["controllers"], serde_json::json!(expect), "{args:?}");
        assert_eq!(v["frames"], 61);
        if expect[0] == expect[1] && expect[0] != "policy" {
            assert!(v["root_orient"].as_f64().unwrap() <= 0.3, "{args:?}: {v}");
        }
    }
    let o = ringside(&["bout", "--red", "robot"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown controller `robot`"), "{}", stderr(&o));
}

#[test]
fn assets_are_found_from_any_directory_and_ringside_assets_overrides_the_lookup() {
    let dir = tempfile::tempdir().unwrap();
    // A decoy `assets/` in the working directory must not be read: the lookup never looks there.
    std::fs::create_dir_all(dir.path().join("assets/mocap")).unwrap();
    std::fs::write(dir.path().join("assets/mocap/Boxing_Toes.bvh"), "not a capture").unwrap();
    let out = dir.path().join("bout.npz");
    let bout = |env: Option<&Path>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ringside"));
        c.current_dir(dir.path()).args(["bout", "--red", "scripted", "--blue", "replay", "--frames", "30", "--json", "--out"]).arg(&out);
        c.env_remove("RINGSIDE_ASSETS");
        if let Some(p) = env {
            c.env("RINGSIDE_ASSETS", p);
        }
        c.output().unwrap()
    };
    let o = bout(None);
    assert!(o.status.success(), "from another directory: {}", stderr(&o));

    // An explicit folder without the assets is an error that names the variable, not a silent fallback.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_clean_error(&bout(Some(&empty)), &["RINGSIDE_ASSETS=", "not an assets folder"]);

    // A copy of the capture elsewhere is used when named.
    let copy = dir.path().join("copy");
    std::fs::create_dir_all(copy.join("mocap")).unwrap();
    for f in ["Boxing_Toes.bvh", "Boxing_Toes.labels.json"] {
        std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mocap").join(f), copy.join("mocap").join(f)).unwrap();
    }
    let o = bout(Some(&copy));
    assert!(o.status.success(), "RINGSIDE_ASSETS=copy: {}", stderr(&o));
}

#[test]
fn study_pools_a_folder_of_bouts_and_sets_two_sets_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    for seed in ["0", "1"] {
        let out = a.join(format!("scripted_{seed}.npz"));
        let o = ringside(&["bout", "--red", "scripted", "--blue", "scripted", "--frames", "150", "--seed", seed, "--out", out.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // An uncorrected bout from a close start penetrates and touches, so the Table 12/13 counts are not zero
    // (seed 2: its policy fighters meet within the 150 frames).
    let off = b.join("off.npz");
    let o = ringside(&["bout", "--physics", "off", "--frames", "150", "--seed", "2", "--start-distance", "0.6", "--out", off.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));

    let o = ringside(&["study", a.to_str().unwrap(), "--against", b.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sets: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(sets.as_array().unwrap().len(), 2);
    let bouts = sets[0]["bouts"].as_array().unwrap();
    assert_eq!(bouts.len(), 2);
    // Each bout's figures are those `ringside physics --mode detect --volume` gives the same file; the
    // pooled counts are their sums.
    for (k, name) in ["scripted_0.npz", "scripted_1.npz"].iter().enumerate() {
        let file = a.join(name);
        let o = ringside(&["physics", file.to_str().unwrap(), "--mode", "detect", "--volume", "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let f = &bouts[k];
        assert_eq!(f["of"], p["impact_after"]["pooled"]["of"], "{name}");
        assert_eq!(f["of_ab"], p["impact_after"]["pooled"]["of_ab"], "{name}");
        assert_eq!(f["penetration_frames"], p["penetrating_frames_before"], "{name}");
        assert_eq!(f["volume_frames"], p["volume_before"]["penetrating_frames"], "{name}");
        let hits = p["hits"].as_array().unwrap().iter().map(|h| h.as_u64().unwrap()).sum::<u64>();
        assert_eq!(f["hits"].as_u64().unwrap(), hits, "{name}");
    }
    let pooled = &sets[0]["pooled"];
    for key in ["frames", "of", "of_ab", "contact_frames", "penetration_frames", "hits"] {
        let sum: u64 = bouts.iter().map(|f| f[key].as_u64().unwrap()).sum();
        assert_eq!(pooled[key].as_u64().unwrap(), sum, "{key}");
    }
    let b_pooled = &sets[1]["pooled"];
    assert!(b_pooled["penetration_frames"].as_u64().unwrap() > 0 && b_pooled["of"].as_u64().unwrap() > 0, "{b_pooled}");
    // Bodies read from a bout are rigid: no bone strays from its frame-0 length.
    assert!(b_pooled["max_bone_deviation_cm"].as_f64().unwrap() < 0.1, "{b_pooled}");

    let plots = dir.path().join("plots");
    let o = ringside(&["study", a.to_str().unwrap(), "--against", b.to_str().unwrap(), "--plots", plots.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["A_scripted_0.png", "A_scripted_1.png", "B_off.png", "pooled.png"] {
        let png = std::fs::read(plots.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{name}: {} bytes", png.len());
    }

    let o = ringside(&["study", a.to_str().unwrap(), "--against", b.to_str().unwrap(), "--csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 3 + 2, "header, 2 + 1 bouts, 2 pooled rows: {csv}");
    assert!(lines.iter().all(|l| l.split(',').count() == lines[0].split(',').count()), "{csv}");
    let o = ringside(&["study", a.to_str().unwrap(), "--against", off.to_str().unwrap(), "--markdown"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8(o.stdout).unwrap().contains("| pooled | A | B |"));

    // Bad input: an empty folder, a one-fighter file, a missing path.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_clean_error(&ringside(&["study", empty.to_str().unwrap()]), &["empty", "holds no bout"]);
    let single = dir.path().join("single.npz");
    assert!(ringside(&["convert", &capture(), single.to_str().unwrap()]).status.success());
    assert_clean_error(&ringside(&["study", single.to_str().unwrap()]), &["single.npz", "two-fighter"]);
    assert_clean_error(&ringside(&["study", "no/such/folder"]), &["no/such/folder"]);
}

#[test]
fn view_writes_a_self_contained_page_with_every_frame_capsule_and_hit() {
    let dir = tempfile::tempdir().unwrap();
    let bout = dir.path().join("bout.npz");
    let o = ringside(&["bout", "--red", "scripted", "--blue", "scripted", "--frames", "200", "--seed", "2", "--out", bout.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o_bout = o.stdout.clone();
    let o = ringside(&["view", bout.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(dir.path().join("bout.html")).unwrap();
    // Nothing fetched from the network: no external script, style or image.
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"), "the page loads something from the network");
    let json = html.split("const BOUT = ").nth(1).and_then(|r| r.split(";\n").next()).expect("the bout data in the page");
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    assert_eq!(v["frames"], 201);
    let caps = v["capsules_mm"].as_array().unwrap();
    assert_eq!(caps.len(), 201);
    assert!(caps.iter().all(|r| r.as_array().unwrap().len() == 2 * 23 * 6));
    // The hits it marks are the ones `ringside physics --mode detect` finds in the same file.
    let o = ringside(&["physics", bout.to_str().unwrap(), "--mode", "detect", "--json"]);
    let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let hits = p["hits"].as_array().unwrap().iter().map(|h| h.as_u64().unwrap()).sum::<u64>();
    assert_eq!(v["hits"].as_array().unwrap().len() as u64, hits);
    assert_eq!(v["depth_cm"].as_array().unwrap().len(), 201);
    // The header also gives the hits the bout scored as it ran, as `ringside bout` printed them.
    let b: serde_json::Value = serde_json::from_slice(&o_bout).unwrap();
    assert_eq!(v["summary"]["scored_hits"], b["hits"], "{} vs {}", v["summary"], b);
    assert_eq!(v["summary"]["scored_blocks"], b["blocks"], "{} vs {}", v["summary"], b);

    let single = dir.path().join("single.npz");
    assert!(ringside(&["convert", &capture(), single.to_str().unwrap()]).status.success());
    assert_clean_error(&ringside(&["view", single.to_str().unwrap()]), &["single.npz", "two-fighter"]);
    assert_clean_error(&ringside(&["view", bout.to_str().unwrap(), "--out", bout.to_str().unwrap()]), &["overwrite the bout"]);
}

#[test]
fn physics_metadata_describes_the_rows_written_and_off_marks_physics_as_not_computed() {
    use ringside_motion::formats::bout::Bout;
    let dir = tempfile::tempdir().unwrap();
    let off = dir.path().join("off.npz");
    let o = ringside(&["bout", "--physics", "off", "--frames", "60", "--seed", "0", "--start-distance", "0.6", "--out", off.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = Bout::read(&off).unwrap();
    assert!(!b.arrays.contains_key("contacts") && !b.int_arrays.contains_key("ring_violation"), "{:?}", b.arrays.keys());
    assert_eq!(b.metadata["physics_computed"], false);

    let resolved = dir.path().join("resolved.npz");
    let o = ringside(&["physics", off.to_str().unwrap(), "--mode", "resolve", "--out", resolved.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = Bout::read(&resolved).unwrap();
    assert_eq!(r.metadata["physics_mode"], "resolve");
    assert_eq!(r.metadata["physics_computed"], true);
    // Rows from frame 0 of the written file, one per frame.
    assert_eq!(r.metadata["annotations_first_frame"], 0);
    assert_eq!(r.arrays["penetration_before"].shape()[0], r.frames());

    let passed = dir.path().join("passed.npz");
    let o = ringside(&["physics", resolved.to_str().unwrap(), "--mode", "off", "--out", passed.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let q = Bout::read(&passed).unwrap();
    assert!(!q.arrays.contains_key("penetration_before"), "the input's annotations are not carried over as if measured");
    assert_eq!(q.metadata["physics_computed"], false);
    assert_eq!(q.metadata["physics_mode"], "off");
}

#[test]
fn z_up_and_odd_unit_bvh_files_read_as_the_original_and_the_written_convention_follows_the_options() {
    use ringside_motion::formats::bout::Bout;
    use ringside_motion::formats::bvh::{Bvh, UpAxis};
    use ringside_motion::formats::retarget::{bvh_to_clip, clip_to_bvh_as, JointMap};
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    // Written Z-up in metres (Blender's export convention: the same motion in Z-up axes).
    assert!(ringside(&["convert", &capture(), &p("y.bvh")]).status.success());
    assert!(ringside(&["convert", &capture(), &p("z.bvh"), "--out-unit", "m", "--out-up", "z"]).status.success());
    assert_ne!(std::fs::read(p("y.bvh")).unwrap(), std::fs::read(p("z.bvh")).unwrap(), "--out-unit/--out-up change the file");
    let o = ringside(&["inspect", &p("z.bvh"), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["unit"].as_str(), v["up"].as_str()), (Some("metre"), Some("z")), "the unit guessed, the up axis detected");
    // From a bout .npz, --unit and --up name the written convention (no BVH input for them to describe).
    assert!(ringside(&["convert", &capture(), &p("c.npz")]).status.success());
    assert!(ringside(&["convert", &p("c.npz"), &p("z2.bvh"), "--unit", "m", "--up", "z"]).status.success());
    let v: serde_json::Value = serde_json::from_slice(&ringside(&["inspect", &p("z2.bvh"), "--json"]).stdout).unwrap();
    assert_eq!((v["unit"].as_str(), v["up"].as_str()), (Some("metre"), Some("z")));

    // Read back (up detected), the Z-up file gives the original's positions and rotations.
    assert!(ringside(&["convert", &p("z.bvh"), &p("z.npz")]).status.success());
    let (a, b) = (Bout::read(Path::new(&p("c.npz"))).unwrap(), Bout::read(Path::new(&p("z.npz"))).unwrap());
    let (mut dp, mut dr) = (0.0f64, 0.0f64);
    for (x, y) in a.fighters[0].poses.iter().zip(&b.fighters[0].poses) {
        for j in 0..21 {
            dp = dp.max((x.positions[j] - y.positions[j]).length());
            dr = dr.max((x.rotations[j] - y.rotations[j]).to_cols_array().iter().fold(0.0, |m, v| m.max(v.abs())));
        }
    }
    assert!(dp < 1e-3 && dr < 1e-3, "Z-up read back: positions {dp} m, rotations {dr}");
    // Read as Y-up, it lies down: said, not silent.
    let o = ringside(&["convert", &p("z.bvh"), &p("lying.npz"), "--up", "y"]);
    assert!(o.status.success() && stderr(&o).contains("lies down") && stderr(&o).contains("--up z"), "{}", stderr(&o));

    // A file in no standard unit (the CMU database's common conversion: 1 unit = 0.056444 m).
    let bvh = Bvh::read(Path::new(&capture())).unwrap();
    let clip = bvh_to_clip(&bvh, &JointMap::detect(&bvh).unwrap(), ringside_motion::formats::bvh::Unit::Centimetre, UpAxis::Y).unwrap();
    clip_to_bvh_as(&clip, 0.056444, UpAxis::Y).write(Path::new(&p("cmu.bvh"))).unwrap();
    let o = ringside(&["inspect", &p("cmu.bvh"), "--json"]);
    assert!(stderr(&o).contains("no standard unit"), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = v["metres_per_unit"].as_f64().unwrap();
    assert!(v["unit"].is_null() && (m / 0.056444 - 1.0).abs() < 0.15, "guessed {m} m per unit");
    assert!(ringside(&["convert", &p("cmu.bvh"), &p("cmu.npz"), "--scale", "0.056444"]).status.success());
    let c = Bout::read(Path::new(&p("cmu.npz"))).unwrap();
    let d = c.fighters[0].poses.iter().zip(&a.fighters[0].poses).map(|(x, y)| (x.positions[4] - y.positions[4]).length()).fold(0.0, f64::max);
    assert!(d < 1e-3, "--scale reads it at its size: head off by {d} m");
    let o = ringside(&["inspect", &p("cmu.bvh"), "--scale=0"]);
    assert!(!o.status.success() && stderr(&o).contains("metres per file unit"), "{}", stderr(&o));
}

#[test]
fn offline_resolve_of_a_fixed_bout_stays_as_smooth_as_its_input() {
    let dir = tempfile::tempdir().unwrap();
    // Policy bouts made without physics: a close start (0.6 m, 14 cm deep) with the policy's chunks as
    // predicted, and a longer one at 0.8 m with them blended (the env's default). A close start with blended
    // chunks is smoother to begin with, and the correction's stops of the arms against the opponent, which a
    // fixed bout cannot see coming, weigh more in it. The fixtures are the previous default's bouts (the README's
    // figures): what is tested is the correction, and a model change should not change its input.
    // The bouts run on the pinned numerics (ringside_policy::numerics): the same bits on every x86-64 CPU with
    // AVX2 and FMA, which tests/golden.rs checks, so the 1.1x bounds below judge the same bouts on every machine
    // (unpinned, one CPU family measured 1.12x where another measured 1.03x on the same seed).
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/checkpoints/previous_default");
    for (frames, seed, start, blend) in [("400", "0", "0.6", false), ("900", "2", "0.8", true)] {
        let (off, fixed) = (dir.path().join(format!("off{seed}.npz")), dir.path().join(format!("fixed{seed}.npz")));
        let mut args = vec!["bout", "--model", model, "--physics", "off", "--frames", frames, "--seed", seed, "--start-distance", start, "--out", off.to_str().unwrap(), "--json"];
        if !blend {
            args.push("--no-chunk-blend");
        }
        let o = ringside(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = ringside(&["physics", off.to_str().unwrap(), "--mode", "resolve", "--out", fixed.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(p["max_depth_before_m"].as_f64().unwrap() > 0.05, "the input must penetrate: {p}");
        assert_eq!(p["frames_over_tolerance_after"], 0);
        let o = ringside(&["study", off.to_str().unwrap(), fixed.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let (a, b) = (&v[0]["bouts"][0], &v[0]["bouts"][1]);
        let f = |x: &serde_json::Value, k: &str| x[k].as_f64().unwrap();
        let which = format!("{frames} frames from {start} m, blend {blend}");
        assert!(f(b, "max_depth_cm") <= 1.0 + 1e-6, "{which}: depth {}", f(b, "max_depth_cm"));
        assert!(f(b, "jitter") <= 1.1 * f(a, "jitter"), "{which}: jitter {} vs input {}", f(b, "jitter"), f(a, "jitter"));
        assert!(f(b, "foot_slide_cm") <= 1.1 * f(a, "foot_slide_cm"), "{which}: FS {} vs {}", f(b, "foot_slide_cm"), f(a, "foot_slide_cm"));
        // A fixed bout cannot see a punch coming: where a glove arrives deep in the body in one frame, that
        // frame's correction has to undo it at once, so a root may step further than the input's once or twice,
        // but never by more than the depth removed (plus a hit's push-back, at most 1 m/s), and rarely.
        let corrected = ringside_motion::formats::bout::Bout::read(&fixed).unwrap();
        let steps_out: Vec<f64> = corrected
            .fighters
            .iter()
            .flat_map(|f| f.poses.windows(2).map(|w| 100.0 * (w[1].positions[0] - w[0].positions[0]).length()))
            .collect();
        let largest_in = f(a, "max_root_step_cm");
        let bound = largest_in + 100.0 * p["max_depth_before_m"].as_f64().unwrap() + 100.0 / 30.0;
        assert!(f(b, "max_root_step_cm") <= bound, "{which}: root step {} vs {largest_in}, bound {bound}", f(b, "max_root_step_cm"));
        let pops = steps_out.iter().filter(|&&s| s > largest_in + 2.0).count();
        assert!(pops * 100 <= steps_out.len(), "{which}: {pops} root steps more than 2 cm beyond the input's largest, of {}", steps_out.len());
    }
}

#[test]
fn re_detecting_a_saved_resolve_bout_reproduces_its_stored_hits_blocks_and_contacts_exactly() {
    use ringside_motion::formats::bout::Bout;
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("saved.npz");
    let o = ringside(&["bout", "--red", "scripted", "--blue", "scripted", "--frames", "600", "--seed", "2", "--out", saved.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The same file corrected offline, whose rows moved too.
    let fixed = dir.path().join("fixed.npz");
    let off = dir.path().join("off.npz");
    let o = ringside(&["bout", "--physics", "off", "--frames", "300", "--seed", "0", "--start-distance", "0.6", "--out", off.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(ringside(&["physics", off.to_str().unwrap(), "--mode", "resolve", "--out", fixed.to_str().unwrap()]).status.success());
    let mut events = 0;
    for file in [&saved, &fixed] {
        let again = dir.path().join("again.npz");
        let o = ringside(&["physics", file.to_str().unwrap(), "--mode", "detect", "--out", again.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let (a, b) = (Bout::read(file).unwrap(), Bout::read(&again).unwrap());
        for key in ["hits", "blocks", "contacts", "penetration_before"] {
            let stored = &a.arrays[&format!("stored_{key}")];
            assert_eq!(stored, &b.arrays[key], "{}: stored_{key} vs re-detected {key}", file.display());
        }
        events += a.arrays["stored_hits"].shape()[0] + a.arrays["stored_blocks"].shape()[0];
    }
    assert!(events > 0, "the bouts must hold hits or blocks for the check to mean something");
}

#[test]
fn physics_counts_each_fighters_hits_and_blocks_as_the_bout_scored_them() {
    // In `detect` the bout scores its events on the poses it writes, so re-detecting the file must give every
    // fighter the same hits and blocks: a block is the guard owner's, in both.
    let dir = tempfile::tempdir().unwrap();
    let bout = dir.path().join("detect.npz");
    let o = ringside(&["bout", "--red", "scripted", "--blue", "scripted", "--physics", "detect", "--frames", "900", "--seed", "1", "--out", bout.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = ringside(&["physics", bout.to_str().unwrap(), "--mode", "detect", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(p["hits"], b["hits"], "physics {} vs bout {}", p, b);
    assert_eq!(p["blocks"], b["blocks"], "physics {} vs bout {}", p, b);
    assert_ne!(b["blocks"][0], b["blocks"][1], "the fighters must block unequally for the check to tell who blocked: {b}");
}

#[test]
fn bench_env_times_only_the_pairings_asked_for() {
    let o = ringside(&["bench", "env", "--only", "scripted", "--only", "replay", "--num-envs", "2", "--steps", "3", "--threads", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["scripted_vs_scripted_fps"].as_f64().unwrap() > 0.0);
    assert!(v["replay_vs_replay_fps"].as_f64().unwrap() > 0.0);
    assert!(v["policy_vs_policy_fps"].is_null() && v["external_vs_replay_fps"].is_null(), "{v}");
    // A usage error: clap's exit code 2, naming the value and the choices.
    let o = ringside(&["bench", "env", "--only", "fastest"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("'fastest'") && stderr(&o).contains("external-scripted"), "{}", stderr(&o));
}

#[test]
fn bench_policy_and_train_time_each_case_again_unpinned_in_the_same_run() {
    for (which, native, cost) in [("policy", "native_ms_per_frame", "pin_cost"), ("train", "native_ms_per_step", "pin_cost")] {
        let o = ringside(&["bench", which, "--presets", "tiny", "--threads", "1", "--batch", "1", "--steps", "1", "--no-peer", "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let row = &rows[0];
        let (n, c) = (row[native].as_f64().unwrap(), row[cost].as_f64().unwrap());
        assert!(n > 0.0 && c > 0.0 && c.is_finite(), "bench {which}: {row}");
        // Unpinned itself, the bench has no unpinned peer to time.
        let o = Command::new(env!("CARGO_BIN_EXE_ringside"))
            .args(["bench", which, "--presets", "tiny", "--threads", "1", "--batch", "1", "--steps", "1", "--no-peer", "--json"])
            .env("RINGSIDE_NUMERICS", "native")
            .output()
            .unwrap();
        let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(rows[0][native].is_null(), "bench {which} unpinned: {}", rows[0]);
    }
}

#[test]
fn a_dynamic_bout_s_hits_are_found_again_by_detect_on_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dynamic.npz");
    let o = ringside(&["bout", "--red", "scripted", "--blue", "scripted", "--physics", "dynamic", "--frames", "900", "--seed", "1", "--out", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 901);
    let hits = v["hits"].clone();
    assert!(hits[0].as_u64().unwrap() + hits[1].as_u64().unwrap() > 0, "{v}");
    let d = &v["dynamic"];
    assert_eq!(d["frames"], 900, "{d}");
    assert_eq!(d["hits_measured"], hits[0].as_u64().unwrap() + hits[1].as_u64().unwrap(), "every hit gets its impact measures: {d}");
    for f in 0..2 {
        let err = d["tracking_error_mm"][f].as_f64().unwrap();
        assert!(err > 0.0 && err < 100.0, "{d}");
    }
    assert!(v["max_depth_m"].as_f64().unwrap() <= 0.02, "{v}");
    // Re-detected on the file: the same hits, on the same frames (the file's `hits` against the stored ones).
    let again = ringside(&["physics", out.to_str().unwrap(), "--mode", "detect", "--json"]);
    assert!(again.status.success(), "{}", stderr(&again));
    let w: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(w["hits"], hits);
    let npz = std::fs::File::open(&out).unwrap();
    let mut z = ndarray_npy::NpzReader::new(npz).unwrap();
    let frames = |z: &mut ndarray_npy::NpzReader<std::fs::File>, k: &str| -> Vec<(u32, u32)> {
        let a: ndarray::Array2<f32> = z.by_name(k).unwrap();
        a.rows().into_iter().map(|r| (r[0] as u32, r[1] as u32)).collect()
    };
    let scored = frames(&mut z, "hits.npy");
    // The bout's annotations start at frame 1 (frame 0 is the starting frame); the stored ones at frame 0.
    let stored: Vec<(u32, u32)> = frames(&mut z, "stored_hits.npy");
    assert_eq!(scored, stored);
}

#[test]
fn track_reports_the_capture_and_refuses_bad_settings_by_name() {
    let o = ringside(&["track", &capture(), "--seconds", "10", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 300);
    let mean = v["mean_error_mm"].as_f64().unwrap();
    assert!(mean > 1.0 && mean <= 30.0, "{v}");
    let per_frame: Vec<f64> = v["frame_error_mm"].as_array().unwrap().iter().map(|e| e.as_f64().unwrap()).collect();
    assert_eq!(per_frame.len(), 300);
    assert!((per_frame.iter().sum::<f64>() / 300.0 - mean).abs() < 1e-6, "the frames' errors average to the mean");
    assert_eq!(per_frame.iter().copied().fold(0.0, f64::max), v["worst_frame_error_mm"].as_f64().unwrap());
    assert!(v["first_fall_s"].is_null(), "{v}");
    // The capture's first 10 s stand: no target in the floor, and the worst frame above it is the worst.
    assert_eq!(v["target_in_floor_frames"], 0, "{v}");
    assert_eq!(v["worst_frame_above_floor_error_mm"], v["worst_frame_error_mm"]);
    // From 24 s the capture goes down to the canvas, its pelvis inside the floor: those frames are
    // counted apart, and the worst of the others is no worse than the worst of all.
    let down: serde_json::Value = serde_json::from_slice(&ringside(&["track", &capture(), "--seconds", "30", "--json"]).stdout).unwrap();
    let in_floor = down["target_in_floor_frames"].as_u64().unwrap();
    assert!(in_floor > 30 && in_floor < 300, "{down}");
    let (worst, above) = (down["worst_frame_error_mm"].as_f64().unwrap(), down["worst_frame_above_floor_error_mm"].as_f64().unwrap());
    assert!(above > 0.0 && above < worst, "the capture's worst frame is on the canvas: {worst} against {above} above it");
    let unassisted = ringside(&["track", &capture(), "--seconds", "10", "--assist", "0", "--json"]);
    let u: serde_json::Value = serde_json::from_slice(&unassisted.stdout).unwrap();
    assert!(u["first_fall_s"].as_f64().is_some_and(|t| t > 0.0 && t < 10.0), "{u}");
    assert_clean_error(&ringside(&["track", &capture(), "--rate", "10"]), &["rate_hz", "10"]);
    assert_clean_error(&ringside(&["track", &capture(), "--assist", "nan"]), &["assist"]);
    assert_clean_error(&ringside(&["track", &capture(), "--mass", "0"]), &["--mass", "0"]);
    assert_clean_error(&ringside(&["track", &capture(), "--fighter", "1"]), &["no fighter 1"]);
    assert_clean_error(&ringside(&["bout", "--assist", "0.5"]), &["--assist", "dynamic"]);
}

/// `ringside crosscheck --dynamic`: a short replay bout and the jab tests in both engines, as JSON.
#[cfg(feature = "mujoco")]
#[test]
fn the_dynamics_crosscheck_runs_both_engines_on_the_same_targets() {
    let o = ringside(&["crosscheck", "--dynamic", "--count", "1", "--frames", "45", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["bouts"].as_array().unwrap().len(), 1);
    assert_eq!(v["all"]["frames"], 45);
    assert_eq!(v["all"]["joint_difference_m"].as_array().unwrap().len(), 21);
    for engine in ["rapier", "mujoco"] {
        let e = v["all"]["tracking_error_m"][engine].as_f64().unwrap();
        assert!(e > 0.0 && e < 0.1, "{engine} tracks to {e} m");
    }
    // The jabs land in both engines: every jab is a contact of the glove in each.
    let jabs = &v["all_jabs"];
    assert_eq!(jabs["frames"], 4 * 6 * 30);
    assert!(jabs["hits"]["rapier"].as_u64().unwrap() >= 5, "{jabs}");
    for engine in ["rapier", "mujoco"] {
        assert!(jabs["hit_impulse_total_ns"][engine].as_f64().unwrap() > 0.0, "{jabs}");
    }
}

#[cfg(feature = "mujoco")]
#[test]
fn the_dynamics_crosscheck_refuses_bad_settings_by_name() {
    assert_clean_error(&ringside(&["crosscheck", "--dynamic", "--count", "0"]), &["--count"]);
    assert_clean_error(&ringside(&["crosscheck", "--dynamic", "--distance", "nan"]), &["--distance"]);
    // An unknown engine is the argument parser's error (exit code 2), naming it.
    let o = ringside(&["track", &capture(), "--seconds", "1", "--engine", "bullet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("bullet") && !stderr(&o).contains("panicked"), "{}", stderr(&o));
}
