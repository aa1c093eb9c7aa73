#!/usr/bin/env python3
"""No import cycles between modules: for every crate of the workspace, every `crate::` and
`super::` path in a module's source is an edge between the two sibling modules under their
common ancestor (a parent and its own children are not an edge: a parent declares them). Exits 1
listing each cycle. A regex reading rather than a compiler plugin: paths in `use` and in code
are what create the dependencies, and a false edge can only make the check stricter."""

import re
import sys
from pathlib import Path

PATH = re.compile(r"\b(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
COMMENT = re.compile(r"//.*")


def module_of(src: Path, file: Path):
    parts = list(file.relative_to(src).with_suffix("").parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return tuple(parts)


def resolve(here, kind, segs, modules):
    base = () if kind == "crate" else here[:-1]
    while segs and segs[0] == "super":
        base, segs = base[:-1], segs[1:]
    path = base + tuple(segs)
    # The longest prefix that is a module: the rest names an item inside it.
    while path and path not in modules:
        path = path[:-1]
    return path


def edges_of(src: Path):
    files = sorted(src.rglob("*.rs"))
    modules = {module_of(src, f) for f in files}
    edges = set()
    for f in files:
        here = module_of(src, f)
        for line in f.read_text().splitlines():
            line = COMMENT.sub("", line)
            for kind, rest in PATH.findall(line):
                segs = rest.split("::")[1:]
                there = resolve(here, kind, segs, modules)
                common = 0
                while common < min(len(here), len(there)) and here[common] == there[common]:
                    common += 1
                if common in (len(here), len(there)):
                    continue  # the same module, or a parent and its descendant
                edges.add((here[: common + 1], there[: common + 1]))
    return edges


def cycles(edges):
    graph = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
    found, index, low, stack, on, counter = [], {}, {}, [], set(), [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return found


def main():
    root = Path(__file__).resolve().parent.parent
    bad = 0
    for src in sorted(root.glob("*/src")):
        for comp in cycles(edges_of(src)):
            bad += 1
            names = ", ".join("::".join(m) for m in comp)
            print(f"{src.parent.name}: import cycle between {names}")
    if bad:
        sys.exit(1)
    print("no import cycles between modules")


if __name__ == "__main__":
    main()
