"""scripts/ray_two_nodes.sh's verdict, from the figures files of its runs (examples/rllib_selfplay.py --json):
every env runner ran the worker's own interpreter, outside the checkout, on pinned numerics (the example has
checked their nodes and package origins already). Prints the figures the docs quote.

Usage: python scripts/ray_two_nodes_check.py WORKER_VENV CHECKOUT HIDDEN(0|1) SELFPLAY.json [OTHER.json ...]
"""

import json
import os
import sys


def check(venv, repo, runs):
    """What the example does not enforce itself. It already refused any runner off its pinned node (the worker
    node, or the head node for the comparison) and any `ringside` or assets outside the worker's venv
    (--runner-resource, --compare-on, --expect-package-under); here: the interpreter, the working folder
    and the numerics."""
    for run in runs:
        for i, r in enumerate(run["runners"], 1):
            where = f"{run['mode']}, env runner {i}"
            if not r["python"].startswith(venv + os.sep):
                sys.exit(f"{where}: python {r['python']}, not the worker's venv {venv}")
            if os.path.realpath(r["cwd"]).startswith(repo + os.sep):
                sys.exit(f"{where}: working folder {r['cwd']} is in the checkout")
            if r["numerics"]["mode"] != "pinned":
                sys.exit(f"{where}: numerics {r['numerics']}")


def report(runs, hidden):
    selfplay = runs[0]
    r = selfplay["runners"][0]
    print(f"ray_two_nodes: every env runner on the worker node ({r['node_ip']}, checkout's assets "
          f"{'hidden' if hidden else 'visible'}): ringside {os.path.dirname(r['ringside_file'])}, assets {r['assets']}")
    compare = selfplay["compare"]
    worker, head = compare["median_first"], compare["median_other"]
    rounds = len(compare["rounds_env_steps_per_s"]["first"])
    print(f"ray_two_nodes: self-play sampling only, {len(selfplay['runners'])} env runners, median of {rounds} "
          f"alternating rounds: {worker:.0f} env steps/s on the worker node, {head:.0f} on the head node "
          f"({worker / head:.2f}x), same run")
    for run in runs:
        for name, e in run["evaluation"].items():
            print(f"ray_two_nodes: restored {run['mode']} ({run['physics']}) checkpoint, {name}: return "
                  f"{e['return']:.2f}, hits landed {e['hits_landed']:.2f}, taken {e['hits_taken']:.2f}, "
                  f"falls {e['falls']:.2f}")


def main():
    venv, repo, hidden = os.path.realpath(sys.argv[1]), os.path.realpath(sys.argv[2]), sys.argv[3] == "1"
    runs = []
    for path in sys.argv[4:]:
        with open(path) as f:
            runs.append(json.load(f))
    check(venv, repo, runs)
    report(runs, hidden)


if __name__ == "__main__":
    main()
