"""`ringside windows` on a real bout of the env: every window is the source's frames around its landed punches,
checked with numpy against the bout's own `hits` table, and names its punchers as `agents`."""

import json
import subprocess

import numpy as np


def test_windows_are_the_source_frames_around_the_landed_punches(ringside_bin, tmp_path):
    bout = tmp_path / "bout_1.npz"
    r = subprocess.run([str(ringside_bin), "bout", "--red", "scripted", "--blue", "scripted", "--frames", "900",
                        "--seed", "1", "--out", str(bout)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    src = np.load(bout, allow_pickle=True)
    hits = src["hits"]
    assert len(hits) >= 2, "the scripted boxers landed fewer than 2 punches in 30 s"
    out = tmp_path / "w"
    cmd = [str(ringside_bin), "windows", str(bout), "--out", str(out), "--before", "60", "--after", "20"]
    r = subprocess.run(cmd + ["--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    files = sorted(out.glob("*.npz"))
    assert summary["written"] == len(files) > 0
    frames_total = src["positions"].shape[1]
    covered = set()
    for f in files:
        w = np.load(f, allow_pickle=True)
        meta = json.loads(str(w["metadata"]))
        first, n = meta["first_frame"], meta["frames"]
        assert f.name == f"bout_1_{first:05d}.npz"
        assert np.array_equal(w["positions"], src["positions"][:, first:first + n])
        assert np.array_equal(w["rotations"], src["rotations"][:, first:first + n])
        inside = hits[(hits[:, 0] >= first) & (hits[:, 0] < first + n)]
        assert len(inside) > 0, f"{f.name} holds no landed punch"
        assert meta["agents"] == sorted({int(a) for a in inside[:, 1]})
        assert np.array_equal(w["hits"][:, 0], inside[:, 0] - first)
        covered.update(range(first, first + n))
    # Every landed punch whose window is not cut short by the bout's ends lies in one, with its 60 frames before.
    for frame in hits[:, 0].astype(int):
        if frame >= 60 and frame + 20 < frames_total:
            assert set(range(frame - 60, frame + 21)) <= covered, frame
    # Nothing is overwritten: the same run again into the same folder is refused and names the file.
    before = files[0].read_bytes()
    again = subprocess.run(cmd, capture_output=True, text=True)
    assert again.returncode == 1 and "never overwrites" in again.stderr and files[0].name in again.stderr, again.stderr
    assert files[0].read_bytes() == before
