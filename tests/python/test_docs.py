"""Docs that cannot drift: every Python block of the README and the book (docs/*.md) runs, every `ringside ...`
command line they show is parsed by the CLI (RINGSIDE_PARSE_ONLY: parsed, not run), and every file, folder or
page they point to exists. A checker that cannot fail would prove nothing, so each check is also shown to
refuse a broken example."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md"] + sorted((ROOT / "docs").glob("*.md"))

# What a placeholder of a synopsis line stands for when the line is parsed: a value of its type.
PLACEHOLDERS = {
    "N": "2", "K": "0", "S": "1", "M": "1.0", "P": "0", "LR": "0.001", "DECAY": "0.99", "W": "1", "U": "m",
    "C": "scripted", "PAIRING": "scripted", "PREFIX": "network.", "FILE": "assets/mocap/Boxing_Toes.bvh",
    "IN": "a.npz", "IN2": "b.npz", "OUT": "out.npz", "BOUT": "bout.npz", "PATH": "out", "DIR": "out",
    "MODEL": "assets/models/default", "PAGE.html": "page.html",
}


def blocks(page, language):
    """The fenced code blocks of `language` in a Markdown page."""
    return re.findall(rf"```{language}\n(.*?)```", page.read_text(), flags=re.S)


def concrete(synopsis):
    """A synopsis line (`ringside bout [--seed K] [--physics resolve|detect|off]`) as one command to parse:
    optional groups dropped, the first of alternatives, placeholders replaced by values of their type."""
    line = synopsis.split("  #")[0].split(" # ")[0].strip()
    while re.search(r"\[[^\[\]]*\]", line):
        line = re.sub(r"\[[^\[\]]*\]", "", line)
    line = line.split(" | ")[0]
    words = []
    for word in line.split():
        word = word.replace("...", "")
        word = word.split("|")[0]
        if re.fullmatch(r"[A-Z][A-Z0-9_]*(\.html)?(,[A-Z]+)*", word):
            parts = word.split(",")
            if any(p not in PLACEHOLDERS for p in parts):
                raise ValueError(f"unknown placeholder {word!r} in `{synopsis}`: add it to PLACEHOLDERS")
            word = ",".join(PLACEHOLDERS[p] for p in parts)
        words.append(word)
    return words


def table_commands(text):
    """The `ringside ...` code spans of the "command" column of the Markdown tables in `text` (outside code
    blocks), each as one line; `\\|` in a cell is a literal `|`."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    column = None
    for line in text.splitlines():
        if not line.startswith("|"):
            column = None
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        if column is None:
            column = cells.index("command") if "command" in cells else -1
        elif column >= 0 and column < len(cells) and not re.fullmatch(r"[-:| ]+", line):
            for span in re.findall(r"`([^`]+)`", cells[column]):
                if span.startswith("ringside "):
                    yield span.replace("\\|", "|")


def command_lines():
    for page in PAGES:
        for block in blocks(page, "sh"):
            for line in block.splitlines():
                line = line.strip()
                if line.startswith("ringside "):
                    yield page, line
        for line in table_commands(page.read_text()):
            yield page, line


def parses(ringside_bin, words):
    env = {**os.environ, "RINGSIDE_PARSE_ONLY": "1"}
    out = subprocess.run([str(ringside_bin), *words[1:]], env=env, capture_output=True, text=True, cwd=ROOT)
    return out.returncode == 0, out.stderr


def test_every_command_line_of_the_docs_parses(ringside_bin):
    lines = list(command_lines())
    assert len(lines) >= 15, "the docs show more commands than were found: the block parser is broken"
    failed = []
    for page, line in lines:
        ok, err = parses(ringside_bin, concrete(line))
        if not ok:
            failed.append(f"{page.relative_to(ROOT)}: `{line}`: {err.strip().splitlines()[0]}")
    assert not failed, "\n".join(failed)


def test_a_broken_command_line_fails_the_check(ringside_bin):
    ok, err = parses(ringside_bin, concrete("ringside bout --sede K"))
    assert not ok and "--sede" in err
    ok, _ = parses(ringside_bin, concrete("ringside bout [--seed K] [--physics resolve|detect|off]"))
    assert ok
    with pytest.raises(ValueError, match="unknown placeholder"):
        concrete("ringside bout --frames FRAMES")


def test_the_commands_of_a_table_are_found():
    table = """| figure | value | command |
|---|---|---|
| a | `ringside bout` | `ringside bout --seed K`, then `ringside study IN.npz OUT.npz` (`--json`) |
| b \\| c | 1 | `ringside view A \\| B`; `cargo test` |

| name | use |
|---|---|
| x | `ringside physics` |
"""
    assert list(table_commands(table)) == ["ringside bout --seed K", "ringside study IN.npz OUT.npz", "ringside view A | B"]
    assert any(page.name == "benchmarks.md" for page, _ in command_lines())


def python_blocks():
    for page in PAGES:
        for i, block in enumerate(blocks(page, "python")):
            yield pytest.param(block, id=f"{page.relative_to(ROOT)}#{i}")


@pytest.mark.parametrize("block", list(python_blocks()))
def test_every_python_block_of_the_docs_runs(block, ringside_bin, tmp_path):
    # A block may read the main job's output: a short bout stands in for it.
    (tmp_path / "out").mkdir()
    subprocess.run([str(ringside_bin), "bout", "--frames", "30", "--out", str(tmp_path / "out" / "bout.npz")],
                   check=True, capture_output=True)
    out = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]


# Paths the docs name in backticks or links, rooted in the repository's own folders (outputs such as out/ are
# what commands make, and are not checked).
TRACKED = ("assets/", "docs/", "scripts/", "examples/", "tests/", "policy/", "env/", "motion/", "physics/",
           "bindings/", "checkpoints/", "src/", "cli-full/", "fuzz/", ".ci/")


def pointers(page):
    text = page.read_text()
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if not re.match(r"[a-z]+://", target):
            yield target, (page.parent / target)
    for target in re.findall(r"`([A-Za-z0-9_./-]+)`", text):
        if target.startswith(TRACKED) and "*" not in target:
            yield target, ROOT / target


def missing(page):
    return [t for t, path in pointers(page) if not path.exists()]


def test_every_file_and_page_the_docs_point_to_exists():
    gone = {str(p.relative_to(ROOT)): missing(p) for p in PAGES}
    gone = {k: v for k, v in gone.items() if v}
    assert not gone, gone
    summary = (ROOT / "docs" / "SUMMARY.md").read_text()
    listed = set(re.findall(r"\]\(([^)]+\.md)\)", summary))
    pages = {p.name for p in (ROOT / "docs").glob("*.md")} - {"SUMMARY.md"}
    assert pages <= listed, f"pages the book does not list: {pages - listed}"


def test_a_broken_pointer_fails_the_check(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("See [the guide](no-such-page.md) and `scripts/no_such_script.sh`.\n")
    assert sorted(missing(page)) == ["no-such-page.md", "scripts/no_such_script.sh"]
