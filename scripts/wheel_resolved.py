"""Checks a `pip install --dry-run --report` of the wheel: pip found the dependencies a user's install gets.

Usage: python3 scripts/wheel_resolved.py REPORT.json (scripts/wheel_check.sh calls it).
"""
import json
import sys

WANTED = {"torch": "2.13.0", "numpy": None, "gymnasium": None}

with open(sys.argv[1]) as f:
    got = {i["metadata"]["name"].lower(): i["metadata"]["version"] for i in json.load(f)["install"]}
for name, version in WANTED.items():
    if name not in got or (version and got[name] != version):
        sys.exit(f"wheel_check: pip resolved {name} {got.get(name, 'not at all')}, expected {version or 'any version'}")
print("wheel_check: pip resolves " + ", ".join(f"{n} {got[n]}" for n in WANTED) + f" ({len(got) - 1} packages in all)")
