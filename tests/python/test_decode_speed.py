"""The `decode_speed` example on a short synthetic bout: its figure for the data is recounted with numpy from
the bout's held-out parts (the last fifth of each role's frames, as the policy's data split cuts them), and
every motion it reports covers the same frame steps."""

import json
import pathlib
import subprocess

import numpy as np

from rust_examples import example

REPO = pathlib.Path(__file__).resolve().parents[2]


def held_out_closing_speeds(npz):
    d = np.load(npz, allow_pickle=True)
    pos, names, fps = d["positions"].astype(np.float64), [str(n) for n in d["joint_names"]], float(d["fps"])
    head, hands = names.index("Head"), [names.index("LeftHand"), names.index("RightHand")]
    n = pos.shape[1]
    fnum = (n - 1) // 4 * 4
    ntrain = int(0.8 * fnum) // 4 * 4
    speeds = []
    for role in range(2):
        a, o = pos[role, ntrain:fnum + 1], pos[1 - role, ntrain:fnum + 1]
        for t in range(1, len(a)):
            for h in hands:
                speeds.append((np.linalg.norm(a[t - 1, h] - o[t - 1, head]) - np.linalg.norm(a[t, h] - o[t, head])) * fps)
    return np.array(speeds)


def test_decode_speed_reports_the_data_as_recounted_and_every_motion(ringside_bin, tmp_path):
    data = tmp_path / "set"
    r = subprocess.run([str(ringside_bin), "synth", "--bouts", "1", "--seconds", "20", "--seed", "3", "--out", str(data)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(example("decode_speed")), str(REPO / "assets/models/default"), str(data), "2"],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    speeds = held_out_closing_speeds(next(data.glob("*.npz")))
    assert out["data"]["steps"] == len(speeds)
    assert abs(out["data"]["fast_share_pct"] - 100.0 * np.mean(speeds > 3.0)) < 1e-9
    assert out["data"]["fast_share_pct"] > 0.0, "no fast punch in the held-out data"
    for k in ["decoder_on_data_latent", "one_sampled_step", "reactive_run", "reactive_run_reencoded", "arm_speed_reactive_run"]:
        assert 0.0 <= out[k]["fast_share_pct"] <= 100.0 and np.isfinite(out[k]["p99_mps"]), (k, out[k])
    # Every motion covers the held-out frames: the one-step chunks each their 4 steps from the frame before,
    # the runs whole chunks of 4 after the seed (the last frames of a part short of a chunk are not run).
    assert out["decoder_on_data_latent"]["steps"] == out["one_sampled_step"]["steps"]
    assert out["reactive_run"]["steps"] == out["reactive_run_reencoded"]["steps"]
    assert 0 <= out["data"]["steps"] - out["reactive_run"]["steps"] < 2 * 2 * 4
    assert 0 <= out["data"]["steps"] - out["one_sampled_step"]["steps"] < 2 * 2 * 8
