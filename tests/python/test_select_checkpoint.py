"""scripts/select_checkpoint.py: the protocol's ranking behind the default checkpoint's choice."""
import json
import subprocess

import numpy as np
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent.parent
SCRIPT = REPO / "scripts" / "select_checkpoint.py"
DEFAULT = REPO / "assets" / "models" / "default"


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def test_ranks_models_by_short_bouts_and_writes_the_choice(tmp_path, ringside_bin):
    out = tmp_path / "selection.json"
    r = run(DEFAULT, DEFAULT, "--seeds", "3,4", "--frames", "40", "--ringside", ringside_bin,
            "--bouts-dir", tmp_path / "bouts", "--json", out)
    assert r.returncode == 0, r.stderr
    sel = json.loads(out.read_text())
    assert sel["seeds"] == [3, 4] and sel["frames"] == 40
    assert sel["chosen"] == str(DEFAULT)
    assert len(sel["ranking"]) == 2
    a, b = sel["ranking"]
    # The same model on the same seeds plays the same bouts (determinism), so it scores the same twice.
    assert {k: v for k, v in a.items() if k != "model"} == {k: v for k, v in b.items() if k != "model"}
    assert a["bouts"] == 2 and 0 <= a["whole_bouts"] <= 2 and a["hits_per_fighter"] >= 0
    assert a["foot_slide_cm"] > 0
    # Policy vs policy and against the scripted boxer, both models, both seeds.
    assert len(list((tmp_path / "bouts").glob("*.npz"))) == 8
    guidance = json.loads((DEFAULT / "config.json").read_text())["stage2"].get("guidance_scale", 1.0)
    assert f"chosen: {DEFAULT} at temperature 1, guidance {guidance:g}" in r.stdout


def test_a_temperature_is_a_variant_that_differs_in_its_config_only(tmp_path, ringside_bin):
    out = tmp_path / "selection.json"
    r = run(DEFAULT, "--temperatures", "1,1.5", "--seeds", "3", "--frames", "60", "--ringside", ringside_bin,
            "--bouts-dir", tmp_path / "bouts", "--json", out)
    assert r.returncode == 0, r.stderr
    rows = {row["temperature"]: row for row in json.loads(out.read_text())["ranking"]}
    assert set(rows) == {1.0, 1.5}
    # A wider start noise samples other latents, so the bouts differ.
    a = np.load(tmp_path / "bouts" / "model0_seed3.npz")["positions"]
    b = np.load(tmp_path / "bouts" / "model1_seed3.npz")["positions"]
    assert a.shape == b.shape and not np.array_equal(a, b)
    r = run(DEFAULT, "--temperatures", "0", "--ringside", ringside_bin)
    assert r.returncode != 0 and "--temperatures '0'" in r.stderr


def test_guidance_is_a_variant_that_differs_in_its_config_only(tmp_path, ringside_bin):
    out = tmp_path / "selection.json"
    r = run(DEFAULT, "--guidance", "1,2", "--seeds", "3", "--frames", "60", "--ringside", ringside_bin,
            "--bouts-dir", tmp_path / "bouts", "--json", out)
    assert r.returncode == 0, r.stderr
    rows = {row["guidance"]: row for row in json.loads(out.read_text())["ranking"]}
    assert set(rows) == {1.0, 2.0} and {row["temperature"] for row in rows.values()} == {1.0}
    # Guidance moves the condition away from the opponent-free one, so the bouts differ.
    a = np.load(tmp_path / "bouts" / "model0_seed3.npz")["positions"]
    b = np.load(tmp_path / "bouts" / "model1_seed3.npz")["positions"]
    assert a.shape == b.shape and not np.array_equal(a, b)
    r = run(DEFAULT, "--guidance", "11", "--ringside", ringside_bin)
    assert r.returncode != 0 and "--guidance '11'" in r.stderr


def test_refuses_a_folder_that_is_no_model_and_a_bad_seed_list(tmp_path, ringside_bin):
    r = run(tmp_path, "--ringside", ringside_bin)
    assert r.returncode != 0 and f"{tmp_path} is not a model directory" in r.stderr
    r = run(DEFAULT, "--seeds", "ten", "--ringside", ringside_bin)
    assert r.returncode != 0 and "--seeds 'ten'" in r.stderr


def test_scripted_reports_landed_and_taken_against_the_scripted_boxer(tmp_path, ringside_bin):
    out = tmp_path / "selection.json"
    r = run(DEFAULT, "--seeds", "3", "--frames", "300", "--ringside", ringside_bin,
            "--bouts-dir", tmp_path / "bouts", "--json", out)
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(out.read_text())["ranking"]
    # The same bout played directly: the script must report red's hits as landed and blue's as taken.
    direct = subprocess.run([str(ringside_bin), "bout", "--model", str(DEFAULT), "--seed", "3", "--frames", "300",
                             "--blue", "scripted", "--out", str(tmp_path / "direct.npz"), "--json"],
                            capture_output=True, text=True)
    assert direct.returncode == 0, direct.stderr
    bout = json.loads(direct.stdout)
    assert (row["scripted_landed"], row["scripted_taken"]) == tuple(bout["hits"])
    assert row["scripted_root_orient"] == bout["root_orient"]
    assert (tmp_path / "bouts" / "model0_scripted_seed3.npz").is_file()
    assert "vs scripted: landed / taken" in r.stdout and f' {bout["hits"][0]} / {bout["hits"][1]} = ' in r.stdout


def test_dynamic_physics_plays_simulated_bodies(tmp_path, ringside_bin):
    out = tmp_path / "selection.json"
    r = run(DEFAULT, "--physics", "dynamic", "--seeds", "3", "--frames", "30", "--ringside", ringside_bin,
            "--bouts-dir", tmp_path / "bouts", "--json", out)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["physics"] == "dynamic" and "physics dynamic" in r.stdout
    meta = json.loads(str(np.load(tmp_path / "bouts" / "model0_scripted_seed3.npz")["metadata"]))
    assert meta["physics_mode"] == "dynamic"
