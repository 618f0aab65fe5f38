"""Lends this interpreter's torch, and only torch and what it needs, to another virtual environment: links to
the top-level modules of torch and of its requirements, transitively (the nvidia CUDA wheels, triton, sympy,
...), in a folder FOLDER, and a `.pth` naming FOLDER in the other environment's site-packages. The other
environment's own packages still come first (a `.pth` folder goes after site-packages on sys.path), and
nothing else of this environment is reachable from it, so a dependency the other one lacks fails there as it
would on a machine of its own. Saves a second 2.7 GB torch download (scripts/ray_two_nodes.sh).

Usage: python scripts/borrow_torch.py FOLDER OTHER_SITE_PACKAGES
"""

import importlib.metadata as md
import os
import re
import sys


def closure(root="torch"):
    """The distributions torch needs in this environment (its unconditional requirements whose markers hold
    here, transitively)."""
    seen, todo = {}, [root]
    while todo:
        name = todo.pop()
        key = re.sub(r"[-_.]+", "-", name).lower()
        if key in seen:
            continue
        try:
            dist = md.distribution(name)
        except md.PackageNotFoundError:
            continue  # an optional requirement not installed here
        seen[key] = dist
        for req in dist.requires or []:
            spec, _, marker = req.partition(";")
            if "extra" in marker:
                continue
            if marker.strip() and not _marker_holds(marker):
                continue
            todo.append(re.match(r"[A-Za-z0-9_.\-]+", spec.strip()).group(0))
    return list(seen.values())


def _marker_holds(marker):
    from packaging.markers import Marker

    return Marker(marker.strip()).evaluate()


def top_levels(dist):
    """The first path components a distribution installs in site-packages: its packages, modules and its
    .dist-info folder."""
    names = set()
    for f in dist.files or []:
        first = f.parts[0]
        if first in ("..", "__pycache__") or first.endswith(".pth") or first.startswith("~"):
            continue
        names.add(first)
    return names


def main():
    folder, other_site = os.path.abspath(sys.argv[1]), sys.argv[2]
    os.makedirs(folder, exist_ok=True)
    for entry in os.listdir(folder):
        os.unlink(os.path.join(folder, entry))
    dists = closure()
    if not dists:
        sys.exit("borrow_torch: torch is not installed in this environment")
    linked = set()
    for dist in dists:
        site = str(dist.locate_file(""))
        for name in top_levels(dist):
            src = os.path.join(site, name)
            if name not in linked and os.path.exists(src):
                os.symlink(src, os.path.join(folder, name))
                linked.add(name)
    with open(os.path.join(other_site, "zz_borrowed_torch.pth"), "w") as f:
        f.write(folder + "\n")
    names = sorted(d.metadata["Name"] for d in dists)
    print(f"borrow_torch: {len(names)} distributions lent ({', '.join(names[:6])}{', ...' if len(names) > 6 else ''})")


if __name__ == "__main__":
    main()
