#!/usr/bin/env python3
"""Compares two runs of the same gearscope commands (issue 26's proof that a
refactoring changed no behaviour): every .npy and .csv file must be
byte-identical, every summary.json equal once its run-time fields are
dropped (keys `run_time*`, `*_seconds`, `seconds`, `*_time_s`, `timings`).

Usage: compare_outputs.py BEFORE_DIR AFTER_DIR [SUBDIR...]
Also reports, for information, whether the figures (.svg) and index.html
are identical. Exit status 1 if a compared file differs or is missing.
"""
import json
import pathlib
import sys

RUNTIME_KEYS = {"timings", "seconds"}


def is_runtime(key):
    return (key in RUNTIME_KEYS or key.startswith("run_time") or key.endswith("_seconds")
            or key.endswith("_time_s"))


def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if not is_runtime(k)}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x


def main():
    before, after = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    subdirs = sys.argv[3:] or ["."]
    bad = compared = 0
    info = []
    for sub in subdirs:
        top = before / sub
        for b in [top] if top.is_file() else sorted(top.rglob("*")):
            if not b.is_file():
                continue
            rel = b.relative_to(before)
            a = after / rel
            if b.suffix in (".npy", ".csv") or b.name == "summary.json":
                compared += 1
                if not a.is_file():
                    print(f"MISSING {rel}")
                    bad += 1
                    continue
                if b.name == "summary.json":
                    same = strip(json.loads(b.read_text())) == strip(json.loads(a.read_text()))
                else:
                    same = b.read_bytes() == a.read_bytes()
                print(f"{'same' if same else 'DIFFERENT'} {rel}")
                bad += not same
            elif b.suffix in (".svg", ".html"):
                info.append((rel, a.is_file() and a.read_bytes() == b.read_bytes()))
    n_same = sum(s for _, s in info)
    print(f"(information) figures and pages identical: {n_same} of {len(info)}"
          + "".join(f"\n  differs: {r}" for r, s in info if not s))
    print(f"{compared} files compared, {bad} different or missing")
    return 1 if bad or compared == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
