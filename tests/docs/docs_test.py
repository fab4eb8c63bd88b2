#!/usr/bin/python3
"""docs/ and the README read as reference (docs/config.md is the one page of configuration keys):

- every relative link resolves, to a file and, for a Markdown page, to one of its headings;
- no issue numbers, dated timestamps or load averages (git keeps the history);
- no other page repeats a table row of a configuration key (`section.key`) of docs/config.md;
- no issue numbers in the code, CMake files and scripts either (comments say what the thing is);
- the README's layout map names every folder of the tree that holds code, and only folders and files that exist;
- and tests mirror sources file for file: tests/<dir>/X_test.cc tests <dir>/X.cc or <dir>/X.h, or is a further
  test file of that source named X_<aspect>_test.cc (say mdp_tracker_cue_test.cc); whole binaries (integration/),
  fuzz targets (fuzz/) and shared helpers (support/) are not mirrors.

    docs_test.py   (exit 0 = pass, 1 = fail with every finding listed)
"""
import glob
import os
import re
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FORBIDDEN = [(re.compile(r"\b[Ii]ssues? #?\d"), "an issue number"),
             (re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b"), "a date"),
             (re.compile(r"\bload average", re.I), "a load average")]


def slug(heading):
    """GitHub's anchor of a Markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def pages():
    return [os.path.join(REPO, "README.md")] + sorted(glob.glob(os.path.join(REPO, "docs", "*.md")))


CODE_DIRS = ["bench", "cmake", "config", "core", "daemon", "eval", "net", "pipeline", "scripts", "systemd", "tests",
             "training"]
CODE_EXT = (".cc", ".h", ".py", ".sh", ".cmake", ".txt", ".yaml", ".service", ".conf")


def code_files():
    yield os.path.join(REPO, "CMakeLists.txt")
    for d in CODE_DIRS:
        for root, dirs, files in os.walk(os.path.join(REPO, d)):
            dirs[:] = [x for x in dirs if x not in ("corpus", "__pycache__", "node_modules")]
            for f in files:
                if f.endswith(CODE_EXT):
                    yield os.path.join(root, f)


# tests/ folders that mirror no source folder.
NOT_MIRRORS = ("integration", "fuzz", "support", "viewer", "docs", "bench", "training", "tools")


def mirror_findings():
    """Every tests/<dir>/X_test.cc names its source <dir>/X.(cc|h), or <dir>/S.(cc|h) with X = S_<aspect>."""
    found = []
    tests = os.path.join(REPO, "tests")
    for root, dirs, files in os.walk(tests):
        rel_dir = os.path.relpath(root, tests)
        if rel_dir.split(os.sep)[0] in NOT_MIRRORS:
            dirs[:] = []
            continue
        src_dir = os.path.join(REPO, rel_dir)
        stems = {os.path.splitext(f)[0] for f in os.listdir(src_dir)
                 if f.endswith((".cc", ".h"))} if os.path.isdir(src_dir) else set()
        for f in sorted(files):
            if not f.endswith("_test.cc"):
                continue
            x = f[:-len("_test.cc")]
            parts = x.split("_")
            if not any("_".join(parts[:k]) in stems for k in range(len(parts), 0, -1)):
                found.append("tests/%s/%s: no source %s/%s.cc or .h (tests mirror sources file for file: name it "
                             "after the file it tests, or X_<aspect>_test.cc)" % (rel_dir, f, rel_dir, x))
    return found


def layout_findings():
    """The README's map (the indented block under "## Layout"): each folder in it exists, each file it names
    (x.h, x.py) exists in that folder, and each folder of the tree with code (the top level, pipeline/) is in it."""
    text = open(os.path.join(REPO, "README.md"), encoding="utf-8").read()
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    found, mapped, parents, current = [], set(), {}, None
    for line in section.splitlines():
        m = re.match(r"^    ( *)([a-z_]+/) ", line)
        if m:
            depth = len(m.group(1)) // 2
            parents[depth] = m.group(2)
            current = "".join(parents[d] for d in range(depth + 1))
            mapped.add(current.rstrip("/"))
            if not os.path.isdir(os.path.join(REPO, current)):
                found.append("README.md layout: %s: no such folder" % current)
        elif not line.startswith("    "):
            current = None
        if current:
            for name in re.findall(r"\b([a-z_0-9]+\.(?:h|py))\b", line):
                hits = [r for r, _, fs in os.walk(os.path.join(REPO, current)) if name in fs]
                if not hits:
                    found.append("README.md layout: %s names %s, which is not in that folder" % (current, name))
    code_dirs = [d for d in os.listdir(REPO) if os.path.isdir(os.path.join(REPO, d)) and not d.startswith(".")
                 and d not in ("build", "tests", "cmake") and not d.startswith("build-")]
    code_dirs += ["pipeline/" + d for d in os.listdir(os.path.join(REPO, "pipeline"))
                  if os.path.isdir(os.path.join(REPO, "pipeline", d))]
    for d in sorted(code_dirs):
        if d not in mapped:
            found.append("README.md layout: the folder %s/ is not in the map" % d)
    return found


def main():
    found = mirror_findings() + layout_findings()
    for p in code_files():
        for n, line in enumerate(open(p, encoding="utf-8", errors="replace"), 1):
            m = FORBIDDEN[0][0].search(line)
            if m:
                found.append("%s:%d: an issue number (%r): say what the thing is" % (os.path.relpath(p, REPO), n,
                                                                                    m.group(0)))
    anchors = {}
    for p in pages():
        text = open(p, encoding="utf-8").read()
        code = re.sub(r"```.*?```", "", text, flags=re.S)
        anchors[p] = {slug(h) for h in re.findall(r"^#+ (.*)$", code, re.M)}
    keys = set(re.findall(r"^\| `([a-z_]+\.[a-z_.]+)` \|", open(os.path.join(REPO, "docs", "config.md")).read(), re.M))
    if len(keys) < 50:
        found.append("docs/config.md: only %d key rows found; the table format changed?" % len(keys))
    for p in pages():
        rel = os.path.relpath(p, REPO)
        for n, line in enumerate(open(p, encoding="utf-8"), 1):
            for link in re.findall(r"\]\(([^)\s]+)\)", line):
                if re.match(r"[a-z]+:", link):
                    continue
                path, _, anchor = link.partition("#")
                target = os.path.normpath(os.path.join(os.path.dirname(p), path)) if path else p
                if not os.path.exists(target):
                    found.append("%s:%d: link to %s: no such file" % (rel, n, link))
                elif anchor and target.endswith(".md") and anchor not in anchors.get(target, set()):
                    found.append("%s:%d: link to %s: no such heading" % (rel, n, link))
            for rx, what in FORBIDDEN:
                m = rx.search(line)
                if m:
                    found.append("%s:%d: %s (%r): docs say what is true now; git keeps the history" % (rel, n, what,
                                                                                                      m.group(0)))
            m = re.match(r"^\| `([a-z_]+\.[a-z_.]+)` \|", line)
            if m and m.group(1) in keys and not p.endswith(os.path.join("docs", "config.md")):
                found.append("%s:%d: a table row of the key %s: keys are listed in docs/config.md only (link there)"
                             % (rel, n, m.group(1)))
    for f in found:
        print(f)
    print("%d finding(s) in %d pages" % (len(found), len(pages())))
    sys.exit(1 if found else 0)


if __name__ == "__main__":
    main()
