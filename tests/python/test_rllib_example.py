"""The parts of examples/rllib_selfplay.py that decide without a cluster: the league's matchmaking and the
checks on what the env runners report (scripts/ray_two_nodes.sh runs the rest on a real two-node cluster)."""

import collections
import importlib.util
import pathlib
import types

import pytest

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "rllib_selfplay.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("rllib_selfplay", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def episodes(n):
    return [types.SimpleNamespace(id_=f"{i:032x}") for i in range(n)]


def test_league_puts_learners_against_snapshots_in_half_the_bouts(example):
    mapping = example.league_mapping(["red_it2", "red_it4"], ["blue_it2", "blue_it4"])
    matchups = collections.Counter((mapping("red", e), mapping("blue", e)) for e in episodes(4000))
    learners = matchups[("red", "blue")] / 4000
    red_vs_frozen = sum(v for (r, b), v in matchups.items() if r == "red" and b != "blue") / 4000
    frozen_vs_blue = sum(v for (r, b), v in matchups.items() if r != "red" and b == "blue") / 4000
    assert abs(learners - 0.5) < 0.05 and abs(red_vs_frozen - 0.25) < 0.05 and abs(frozen_vs_blue - 0.25) < 0.05
    # A learner always plays: two snapshots never meet, and every snapshot is used.
    assert all(r == "red" or b == "blue" for r, b in matchups)
    used = {m for pair in matchups for m in pair}
    assert used == {"red", "blue", "red_it2", "red_it4", "blue_it2", "blue_it4"}


def test_league_mapping_is_the_same_in_every_process(example):
    # CRC-32 of the episode id, not Python's per-process string hash: an env runner and a restarted one agree.
    a = example.league_mapping(["red_it1"], ["blue_it1"])
    b = example.league_mapping(["red_it1"], ["blue_it1"])
    eps = episodes(200)
    assert [a("blue", e) for e in eps] == [b("blue", e) for e in eps]
    assert sum(a("blue", e) == "blue_it1" for e in eps) > 0


def test_an_empty_league_is_plain_self_play(example):
    mapping = example.league_mapping([], [])
    assert {(mapping("red", e), mapping("blue", e)) for e in episodes(100)} == {("red", "blue")}


DRIVER = {"ringside": "0.1.0", "ray": "2.61.0", "gymnasium": "1.2.2", "numpy": "2.4.6", "torch": "2.13.0"}


def report(node_resources=("ringside_worker",), assets="/w/venv/lib/site-packages/ringside/assets", **versions):
    """An env runner's report (examples/rllib_selfplay.py's runner_report, plus its node's resources)."""
    return {"node_id": "ab" * 28, "node_resources": list(node_resources),
            "ringside_file": "/w/venv/lib/site-packages/ringside/__init__.py", "assets": assets,
            "versions": dict(DRIVER, **versions)}


def test_runners_that_agree_with_the_driver_pass(example):
    assert example.runner_problems([report(), report()], DRIVER, "ringside_worker", "/w/venv") == []
    # numpy and torch may differ by a patch release between nodes.
    assert example.runner_problems([report(numpy="2.4.5")], DRIVER) == []


def test_version_skew_names_the_runner_the_package_and_both_versions(example):
    problems = example.runner_problems([report(), report(ringside="0.2.0")], DRIVER)
    assert len(problems) == 1
    assert "env runner 2" in problems[0] and "ringside 0.2.0 there, 0.1.0 here" in problems[0]


def test_a_runner_off_its_pinned_node_or_outside_the_wheel_is_refused(example):
    wrong_node = report(node_resources=["ringside_head"])
    from_checkout = report(assets="/checkout/assets")
    problems = example.runner_problems([wrong_node, from_checkout], DRIVER, "ringside_worker", "/w/venv")
    assert any("env runner 1" in p and "'ringside_worker'" in p for p in problems)
    assert any("env runner 2" in p and "assets is /checkout/assets" in p for p in problems)
