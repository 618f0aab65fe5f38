"""The file formats numpy and the Rust code share, checked from numpy's side through the CLI.

1. A bout `.npz` that Rust writes (`ringside convert assets/mocap/Boxing_Toes.bvh OUT.npz`) opens with a
   plain `np.load` (no pickles) and has the documented keys, dtypes and shapes; its metadata is JSON.
2. A bout made by `np.savez` with float64 arrays reads back through Rust (`ringside convert IN.npz OUT.npz`).
3. A DuoBox-like file made here (`np.save` of a dict with two Z-up subjects, random rotations from scipy,
   joint 0 global and the others local) converts (`ringside convert DUOBOX.npy OUT.npz`) to positions
   T·p and global rotations equal to the forward kinematics of the converted local rotations, with
   T = [[1,0,0],[0,0,1],[0,-1,0]], the subjects in name order. Every pickle protocol numpy uses (2 to 5,
   numpy 1's `numpy.core` and numpy 2's `numpy._core` module names) and Fortran-ordered arrays are covered.

The binary comes from conftest.py's `ringside_bin` (built once per session, or $RINGSIDE_BIN).

Run with: .venv/bin/python -m pytest tests/python/test_formats.py
"""

import io
import json
import pathlib
import pickle
import subprocess
from collections import OrderedDict

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

REPO = pathlib.Path(__file__).resolve().parents[2]
CAPTURE = REPO / "assets" / "mocap" / "Boxing_Toes.bvh"
JOINT_NAMES = [
    "Hips", "Spine", "Spine1", "Neck", "Head",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
    "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",
]
PARENTS = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19]
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
FLOAT32_TOLERANCE = 1e-5


@pytest.fixture(scope="module")
def ringside(ringside_bin):
    """Path of the CLI binary (conftest.py builds it once per session)."""
    return ringside_bin


def convert(ringside, source, out):
    """Runs `ringside convert SOURCE OUT`; returns the completed process (the caller checks it)."""
    return subprocess.run([str(ringside), "convert", str(source), str(out)], cwd=REPO,
                          capture_output=True, text=True)


def convert_ok(ringside, source, out):
    result = convert(ringside, source, out)
    assert result.returncode == 0, result.stderr
    return np.load(out)


def test_bout_from_bvh_opens_in_plain_numpy(ringside, tmp_path):
    out = tmp_path / "capture.npz"
    with convert_ok(ringside, CAPTURE, out) as z:
        assert {"positions", "rotations", "fps", "joint_names", "parents", "fighter_names",
                "metadata"} <= set(z.files)
        positions, rotations = z["positions"], z["rotations"]
        assert positions.dtype == np.float32 and rotations.dtype == np.float32
        frames = positions.shape[1]
        assert frames > 0
        assert positions.shape == (1, frames, 21, 3)
        assert rotations.shape == (1, frames, 21, 3, 3)
        assert z["fps"].dtype == np.float64 and z["fps"].shape == ()
        assert float(z["fps"]) == pytest.approx(100.0)
        assert z["joint_names"].dtype.kind == "U" and z["joint_names"].tolist() == JOINT_NAMES
        assert z["parents"].dtype == np.int32 and z["parents"].tolist() == PARENTS
        assert z["fighter_names"].dtype.kind == "U" and z["fighter_names"].shape == (1,)
        assert z["metadata"].dtype.kind == "U" and z["metadata"].shape == ()
        assert isinstance(json.loads(str(z["metadata"])), dict)

    rot = rotations[0].astype(np.float64)
    pos = positions[0].astype(np.float64)
    # Proper rotations...
    identity = np.einsum("tjab,tjcb->tjac", rot, rot)
    assert np.abs(identity - np.eye(3)).max() < 1e-4
    assert np.abs(np.linalg.det(rot) - 1.0).max() < 1e-4
    # ...stored row-major: each bone, seen in its parent's frame (R_parentᵀ · (p_child − p_parent)), is the
    # same in every frame of a rigid-bone capture. Transposed matrices would make it wander.
    for child in range(1, 21):
        parent = PARENTS[child]
        bone = np.einsum("tba,tb->ta", rot[:, parent], pos[:, child] - pos[:, parent])
        assert np.abs(bone - bone[0]).max() < 1e-4, f"bone to joint {child} changes over time"


def test_numpy_savez_bout_reads_back_through_rust(ringside, tmp_path):
    rng = np.random.default_rng(7)
    frames = 6
    positions = rng.normal(size=(2, frames, 21, 3))
    rotations = Rotation.random(2 * frames * 21, random_state=7).as_matrix().reshape(2, frames, 21, 3, 3)
    contacts = rng.uniform(size=(2, frames, 2))
    labels = rng.integers(0, 5, size=(2, frames))
    source = tmp_path / "numpy.npz"
    np.savez(source, positions=positions, rotations=rotations, fps=30.0, contacts=contacts, labels=labels)

    with convert_ok(ringside, source, tmp_path / "rust.npz") as z:
        np.testing.assert_allclose(z["positions"], positions, atol=FLOAT32_TOLERANCE)
        np.testing.assert_allclose(z["rotations"], rotations, atol=FLOAT32_TOLERANCE)
        assert float(z["fps"]) == 30.0
        assert z["fighter_names"].tolist() == ["red", "blue"]
        assert z["contacts"].dtype == np.float32
        np.testing.assert_allclose(z["contacts"], contacts, atol=FLOAT32_TOLERANCE)
        assert z["labels"].dtype == np.int32 and (z["labels"] == labels).all()


def save_pickled_dict(path, data, protocol, numpy_module):
    """Writes `data` as np.save does (an .npy of a 0-d object array), with a chosen pickle protocol and,
    for the text-based GLOBAL opcodes of protocols 2 and 3, numpy 1's or numpy 2's module names."""
    array = np.empty((), dtype=object)
    array[()] = data
    pickled = pickle.dumps(array, protocol=protocol)
    if protocol <= 3:
        pickled = pickled.replace(b"numpy._core.", numpy_module.encode() + b".")
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, {"descr": "|O", "fortran_order": False, "shape": ()})
    path.write_bytes(buffer.getvalue() + pickled)
    # numpy itself reads the file back as the same dict.
    loaded = np.load(path, allow_pickle=True).item()
    assert sorted(loaded) == sorted(data)


def duobox_subjects(frames):
    """Two subjects in Z-up: global positions, joint-0 global and joints 1..20 local rotations."""
    rng = np.random.default_rng(3)
    subjects = {}
    # Inserted out of name order: the converter sorts them.
    for k, name in enumerate(["subject_b", "subject_a"]):
        positions = rng.normal(size=(frames, 21, 3)) + np.array([k, 0.0, 1.0])
        rotations = Rotation.random(frames * 21, random_state=11 + k).as_matrix().reshape(frames, 21, 3, 3)
        subjects[name] = (positions, rotations)
    return subjects


def expected_y_up(positions, local):
    """Positions mapped by T, root rotation left-multiplied by T, then R_glob[j] = R_glob[parent] · R_loc[j]."""
    glob = np.empty_like(local)
    glob[:, 0] = Z_UP_TO_Y_UP @ local[:, 0]
    for j in range(1, 21):
        glob[:, j] = glob[:, PARENTS[j]] @ local[:, j]
    return positions @ Z_UP_TO_Y_UP.T, glob


@pytest.mark.parametrize("protocol, numpy_module", [
    (2, "numpy.core"), (3, "numpy.core"), (3, "numpy._core"), (4, "numpy._core"), (5, "numpy._core"),
])
def test_duobox_converts_to_y_up_global_poses(ringside, tmp_path, protocol, numpy_module):
    frames = 5
    subjects = duobox_subjects(frames)
    (pos_b, rot_b), (pos_a, rot_a) = subjects["subject_b"], subjects["subject_a"]
    data = {
        # float64, with the rotations in Fortran order...
        "subject_b_position": pos_b,
        "subject_b_rotation": np.asfortranarray(rot_b),
        # ...and float32, C order.
        "subject_a_position": pos_a.astype(np.float32),
        "subject_a_rotation": rot_a.astype(np.float32),
    }
    source = tmp_path / "duobox.npy"
    save_pickled_dict(source, data, protocol, numpy_module)

    with convert_ok(ringside, source, tmp_path / "bout.npz") as z:
        assert z["fighter_names"].tolist() == ["subject_a", "subject_b"]
        assert float(z["fps"]) == 120.0
        assert z["positions"].shape == (2, frames, 21, 3)
        for f, name in enumerate(["subject_a", "subject_b"]):
            positions, rotations = subjects[name]
            want_pos, want_rot = expected_y_up(positions, rotations)
            np.testing.assert_allclose(z["positions"][f], want_pos, atol=FLOAT32_TOLERANCE)
            np.testing.assert_allclose(z["rotations"][f], want_rot, atol=FLOAT32_TOLERANCE)


def test_duobox_with_foreign_objects_is_refused_by_name(ringside, tmp_path):
    positions, rotations = duobox_subjects(2)["subject_a"]
    data = {"a_position": positions, "a_rotation": rotations, "b_position": positions,
            "b_rotation": rotations, "extra": OrderedDict()}
    source = tmp_path / "foreign.npy"
    np.save(source, data, allow_pickle=True)
    out = tmp_path / "bout.npz"
    result = convert(ringside, source, out)
    assert result.returncode != 0
    assert "foreign.npy" in result.stderr and "collections.OrderedDict" in result.stderr, result.stderr
    assert not out.exists()
