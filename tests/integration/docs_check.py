#!/usr/bin/env python3
"""The documentation describes the product: no issue numbers or work-session talk in README.md,
CHANGELOG.md, docs/ and models/README.md; README.md within 150 lines of at most 200 characters;
docs/PERFORMANCE.md within 25,000 bytes; every relative link points at a file that exists and, with
an anchor, at a heading of it. Usage: docs_check.py SOURCE_DIR"""
import pathlib
import re
import sys

ROOT = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
DOCS = [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "models" / "README.md"]
DOCS += sorted((ROOT / "docs").glob("*.md"))
HISTORY = re.compile(
    r"\b[Ii]ssues? #?\d+|\bissue-\d+|\b[Tt]asks? \d+\b|"
    r"\b(first|second|third|fourth|fifth|sixth|seventh|this|earlier|previous|next|last) session\b|"
    r"\bsessions before\b")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading):
    text = re.sub(r"`|\*|_(?=\w)|(?<=\w)_", "", heading.strip().lower())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path):
    seen, out = {}, set()
    in_code = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not line.startswith("#"):
            continue
        s = slug(line.lstrip("#"))
        n = seen.get(s, 0)
        out.add(s if n == 0 else f"{s}-{n}")
        seen[s] = n + 1
    return out


problems = []
for doc in DOCS:
    if not doc.exists():
        continue
    text = doc.read_text(encoding="utf-8")
    name = doc.relative_to(ROOT)
    for number, line in enumerate(text.splitlines(), 1):
        m = HISTORY.search(line)
        if m:
            problems.append(f"{name}:{number}: speaks of the project's making: '{m.group(0)}'")
        for target in LINK.findall(line):
            if re.match(r"[a-z]+:", target):
                continue  # http:, https:, mailto:
            file_part, _, anchor = target.partition("#")
            linked = (doc.parent / file_part).resolve() if file_part else doc
            if not linked.exists():
                problems.append(f"{name}:{number}: links to a missing file: {target}")
            elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
                problems.append(f"{name}:{number}: links to a missing heading: {target}")
readme = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
if len(readme) > 150:
    problems.append(f"README.md: {len(readme)} lines (at most 150)")
for number, line in enumerate(readme, 1):
    if len(line) > 200:
        problems.append(f"README.md:{number}: {len(line)} characters (at most 200)")
performance = ROOT / "docs" / "PERFORMANCE.md"
if performance.exists() and performance.stat().st_size > 25000:
    problems.append(f"docs/PERFORMANCE.md: {performance.stat().st_size} bytes (at most 25,000)")
for p in problems:
    print(p)
print(f"docs_check: {len(DOCS)} files, {len(problems)} problems")
sys.exit(1 if problems else 0)
