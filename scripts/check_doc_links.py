#!/usr/bin/env python3
"""Every relative link of the Markdown pages (README.md, docs/, examples/, models/) names a
file of the repository, and a #fragment names a heading of the page it points to (GitHub's
anchors). Prints each broken link; exit 0: none, 1: some, 2: bad use.

    python3 scripts/check_doc_links.py [ROOT]
    python3 scripts/check_doc_links.py --self-test   # shows that a broken link is caught
"""
import os
import re
import sys
import tempfile

LINK = re.compile(r"(?<!\!)\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
FENCE = re.compile(r"^\s*(```|~~~)")


def pages(root):
    for top in ("README.md",):
        if os.path.isfile(os.path.join(root, top)):
            yield os.path.join(root, top)
    for d in ("docs", "examples", "models"):
        for dirpath, _, names in os.walk(os.path.join(root, d)):
            for n in sorted(names):
                if n.endswith(".md"):
                    yield os.path.join(dirpath, n)


def text_lines(path):
    """The lines outside fenced code blocks."""
    out, fenced = [], False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if FENCE.match(line):
                fenced = not fenced
                continue
            if not fenced:
                out.append(line.rstrip("\n"))
    return out


def slug(heading):
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped, spaces to -."""
    h = re.sub(r"`([^`]*)`", r"\1", heading)
    h = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", h)
    h = h.strip().lower()
    h = re.sub(r"[^\w\- ]", "", h)
    return h.replace(" ", "-")


def anchors(path):
    seen, out = {}, set()
    for line in text_lines(path):
        m = HEADING.match(line)
        if not m:
            continue
        s = slug(m.group(2))
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else "%s-%d" % (s, n))
    return out


def check(root):
    problems, cache, count = [], {}, 0
    for page in pages(root):
        rel = os.path.relpath(page, root)
        for lineno, line in enumerate(text_lines(page), 1):
            line = re.sub(r"`[^`]*`", "", line)  # code spans are not links
            for target in LINK.findall(line):
                if re.match(r"^[a-z]+:", target) or target.startswith("mailto:"):
                    continue  # a URL
                count += 1
                path, _, frag = target.partition("#")
                dest = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path \
                    else page
                if not os.path.exists(dest):
                    problems.append("%s: link to %s: no such file" % (rel, target))
                    continue
                if frag and dest.endswith(".md"):
                    if dest not in cache:
                        cache[dest] = anchors(dest)
                    if frag not in cache[dest]:
                        problems.append("%s: link to %s: no heading '#%s' in %s"
                                        % (rel, target, frag, os.path.relpath(dest, root)))
    return problems, count


def self_test():
    with tempfile.TemporaryDirectory() as root:
        os.makedirs(os.path.join(root, "docs"))
        with open(os.path.join(root, "docs", "a.md"), "w") as f:
            f.write("# A page\n\n## The `x` key, and more\n\n[ok](b.md#b) [ok](#the-x-key-and-more)"
                    " [bad](c.md) [bad](b.md#nope)\n\n```\n[not a link](zzz.md)\n```\n")
        with open(os.path.join(root, "docs", "b.md"), "w") as f:
            f.write("# B\n")
        problems, count = check(root)
    ok = count == 4 and len(problems) == 2 and "c.md" in problems[0] and "nope" in problems[1]
    print("self-test: %s (%d links, %d broken: %s)" % ("ok" if ok else "FAILED", count,
                                                       len(problems), "; ".join(problems)))
    return 0 if ok else 1


def main(argv):
    if "--self-test" in argv:
        return self_test()
    if len(argv) > 1 or any(a.startswith("--") for a in argv):
        print(__doc__, file=sys.stderr)
        return 2
    root = argv[0] if argv else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    problems, count = check(root)
    for p in problems:
        print(p)
    print("check_doc_links: %d links, %s" % (count, "all resolve" if not problems
                                              else "%d broken" % len(problems)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
