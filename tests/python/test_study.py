"""`ringside study`'s contact-impact counts (the paper's Table 13: hand contacts, #OF, #OF-AB) recounted here
from the stored joint positions alone, in numpy and scipy (qhull), by the definitions of
physics/src/impact.rs's module docs:

- a contact: a hand joint (LeftHand 8, RightHand 12) within 5 cm (inclusive) of the other body's 20 bone
  prisms (triangular, 5 cm centroid-to-vertex, vertices rounded to 1 mm; 0 inside a prism);
- a root: the Hips joint projected to the ground; a fighter moves forward when its root's displacement over
  the frame, along the unit vector to the other root at the previous frame, is > 0 (backward: < 0);
- #OF: contact frames t >= 1 where the opponent moves forward; #OF-AB: those where the agent also moves
  backward; both directions pooled.

Distances within 1e-6 m of the 5 cm threshold could go either way in floating point: the Rust count must lie
between the recounts that take them as out and as in.
"""

import json
import subprocess

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from test_penetration_volume import BONES, reference_prism

HANDS = (8, 12)
HIPS = 0
CONTACT_M = 0.05
EPS = 1e-6


def closest_on_triangles(p, a, b, c):
    """The closest point to p on each triangle (a[i], b[i], c[i]), by Voronoi regions of the triangle."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = (ab * ap).sum(1), (ac * ap).sum(1)
    bp = p - b
    d3, d4 = (ab * bp).sum(1), (ac * bp).sum(1)
    cp = p - c
    d5, d6 = (ab * cp).sum(1), (ac * cp).sum(1)
    vc, vb, va = d1 * d4 - d3 * d2, d5 * d2 - d1 * d6, d3 * d6 - d5 * d4
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        face = a + ab * (vb / denom)[:, None] + ac * (vc / denom)[:, None]
        on_bc = b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None]
        on_ac = a + ac * (d2 / (d2 - d6))[:, None]
        on_ab = a + ab * (d1 / (d1 - d3))[:, None]
    out = face
    for cond, q in [
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), on_bc),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), on_ac),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), on_ab),
        ((d3 >= 0) & (d4 <= d3), b),
        ((d1 <= 0) & (d2 <= 0), a),
    ]:
        out = np.where(cond[:, None], q, out)
    return out


def hand_distances(hands, joints):
    """Distances of the points `hands` (k, 3) to the union of the prisms of the body `joints` (21, 3): 0 inside
    a prism, else the distance to the nearest prism surface."""
    hulls = [ConvexHull(reference_prism(joints[p], joints[c])) for p, c in BONES]
    tri = np.concatenate([h.points[h.simplices] for h in hulls])  # (n, 3, 3)
    out = []
    for x in hands:
        if any(np.all(h.equations[:, :3] @ x + h.equations[:, 3] <= 1e-12) for h in hulls):
            out.append(0.0)
            continue
        q = closest_on_triangles(np.broadcast_to(x, tri[:, 0].shape), tri[:, 0], tri[:, 1], tri[:, 2])
        out.append(float(np.linalg.norm(q - x, axis=1).min()))
    return np.array(out)


def forward(prev, cur, other_prev):
    g = lambda p: np.array([p[HIPS, 0], 0.0, p[HIPS, 2]])
    to_other = g(other_prev) - g(prev)
    n = np.linalg.norm(to_other)
    return None if n <= 1e-9 else float((g(cur) - g(prev)) @ (to_other / n))


def recount(positions):
    """(contacts, of, of_ab) as (low, high) pairs: borderline distances taken as out, then as in."""
    pos = positions.astype(np.float64)
    frames = pos.shape[1]
    counts = {k: [0, 0] for k in ("contact_frames", "of", "of_ab")}
    for t in range(frames):
        fwd = [None, None] if t == 0 else [forward(pos[f, t - 1], pos[f, t], pos[1 - f, t - 1]) for f in (0, 1)]
        for agent in (0, 1):
            opp = 1 - agent
            d = hand_distances(pos[agent, t, list(HANDS)], pos[opp, t])
            for k, touching in enumerate((np.any(d <= CONTACT_M - EPS), np.any(d <= CONTACT_M + EPS))):
                if not touching:
                    continue
                counts["contact_frames"][k] += 1
                if fwd[opp] is not None and fwd[opp] > 0:
                    counts["of"][k] += 1
                    if fwd[agent] is not None and fwd[agent] < 0:
                        counts["of_ab"][k] += 1
    return counts


@pytest.fixture(scope="module")
def bouts(tmp_path_factory, ringside_bin):
    d = tmp_path_factory.mktemp("study")
    runs = {
        "off_close.npz": ["--physics", "off", "--start-distance", "0.6", "--seed", "0"],
        "resolve_close.npz": ["--start-distance", "0.6", "--seed", "3"],
        "scripted.npz": ["--red", "scripted", "--blue", "scripted", "--seed", "1"],
    }
    for name, extra in runs.items():
        r = subprocess.run([str(ringside_bin), "bout", "--frames", "150", "--out", str(d / name), "--json", *extra],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    r = subprocess.run([str(ringside_bin), "study", str(d), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d, json.loads(r.stdout)[0]


def test_study_contact_impact_counts_match_a_recount_from_positions(bouts):
    d, study = bouts
    assert [pathlib_name(b["name"]) for b in study["bouts"]] == ["off_close.npz", "resolve_close.npz", "scripted.npz"]
    touching = 0
    for b in study["bouts"]:
        with np.load(b["name"]) as z:
            counts = recount(z["positions"])
        for key, (low, high) in counts.items():
            assert low <= b[key] <= high, f"{b['name']}: {key} {b[key]} vs recount {low}..{high}"
        touching += b["of"]
    assert touching > 0, "the bouts must exercise #OF (close starts touch)"
    pooled = study["pooled"]
    for key in ("contact_frames", "of", "of_ab"):
        assert pooled[key] == sum(b[key] for b in study["bouts"])
    assert pooled["of_ab_ratio"] == pytest.approx(pooled["of_ab"] / pooled["of"])


def pathlib_name(p):
    return p.rsplit("/", 1)[-1]
