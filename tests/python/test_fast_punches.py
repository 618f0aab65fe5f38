"""The bout summary's fast punches per minute, recounted from the written positions with numpy: peaks of a
hand's closing speed on the opponent's Head joint above 3 m/s (a peak: above the next step's speed, at least
the previous step's)."""

import json
import subprocess

import numpy as np


def recount(npz, min_speed=3.0):
    d = np.load(npz, allow_pickle=True)
    pos, names, fps = d["positions"], [str(n) for n in d["joint_names"]], float(d["fps"])
    head, hands = names.index("Head"), [names.index("LeftHand"), names.index("RightHand")]
    frames = pos.shape[1]
    out = []
    for me in range(2):
        n = 0
        for h in hands:
            gap = np.linalg.norm(pos[me, :, h] - pos[1 - me, :, head], axis=1)
            v = (gap[:-1] - gap[1:]) * fps
            mid = v[1:-1]
            n += int(np.sum((mid > min_speed) & (mid >= v[:-2]) & (mid > v[2:])))
        out.append(n * 60.0 * fps / (frames - 1))
    return out


def test_bout_fast_punches_match_a_recount_from_positions(ringside_bin, tmp_path):
    out = tmp_path / "scripted.npz"
    r = subprocess.run([str(ringside_bin), "bout", "--red", "scripted", "--blue", "scripted", "--frames", "600",
                        "--seed", "1", "--out", str(out), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    reported = json.loads(r.stdout)["fast_punches_per_min"]
    expected = recount(out)
    assert sum(expected) > 0, "the scripted boxers threw no fast punch in 20 s"
    assert np.allclose(reported, expected, rtol=0, atol=1e-9), (reported, expected)
