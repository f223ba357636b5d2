#!/usr/bin/env python3
"""Compares two `suav reproduce` folders file by file, timings aside:
`python3 scripts/compare-runs.py BEFORE AFTER` (docs/architecture.md, "Results unchanged").

Every file under A is compared with the same path under B:
- byte-identical files are counted as such;
- JSON files (summary.json, compare.json, solve.json, simulation.json, accuracy.json, chain.json,
  manifest.json, ...) are parsed and compared value by value (floats by their bits, as parsed
  from the same text), with the timing keys removed (TIMING_KEYS, at any depth);
- solution.sdcoc / checkpoint containers: header, metadata JSON (timing keys removed) and every
  array bit for bit, except the timing arrays (TIMING_ARRAYS);
- CSV files with a timing column (convergence.csv: `seconds`) compared without that column;
- markdown: line by line after masking the Table 2 `seconds` column.
- manifest.json: a listed file's size and hash are compared where the file is byte-identical
  (otherwise the file's own comparison decides);
- figures and report.html: byte-identical or not compared (the convergence figures plot the
  solves' seconds).
Prints every difference; exit status 1 if any difference is not a timing.
"""
import json, struct, sys, os, csv, io, re

TIMING_KEYS = {"seconds", "solve_seconds", "iteration_seconds", "solve_s", "setup_s",
               "simulate_s", "wall_s", "elapsed_s", "seconds_total", "total_seconds"}
TIMING_ARRAYS = {"iteration_seconds"}

def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in TIMING_KEYS}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v

def diffs(a, b, path=""):
    out = []
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'B' if k not in a else 'A'}")
            else:
                out += diffs(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} vs {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            out += diffs(x, y, f"{path}[{i}]")
    else:
        if type(a) != type(b) or (a != b and not (a != a and b != b)):
            out.append(f"{path}: {a!r} vs {b!r}")
    return out

def container(path):
    b = open(path, "rb").read()
    magic, ver, n = b[:8], struct.unpack("<I", b[8:12])[0], struct.unpack("<Q", b[12:20])[0]
    meta = json.loads(b[20:20 + n])
    arrays, off = {}, 20 + n
    for a in meta["arrays"]:
        arrays[a["name"]] = b[off:off + 8 * a["len"]]
        off += 8 * a["len"]
    return magic, ver, meta, arrays

def cmp_file(pa, pb, rel):
    ba, bb = open(pa, "rb").read(), open(pb, "rb").read()
    if ba == bb:
        return "identical", []
    name = os.path.basename(rel)
    if name.endswith(".sdcoc"):
        ma, va, meta_a, arr_a = container(pa)
        mb, vb, meta_b, arr_b = container(pb)
        d = []
        if (ma, va) != (mb, vb):
            d.append("header differs")
        d += diffs(strip(meta_a), strip(meta_b), "meta")
        for k in sorted(set(arr_a) | set(arr_b)):
            if k in TIMING_ARRAYS:
                continue
            if arr_a.get(k) != arr_b.get(k):
                d.append(f"array {k} differs")
        return "same but timings", d
    if name.endswith(".json"):
        ja, jb = json.loads(ba), json.loads(bb)
        if name == "manifest.json":
            # A listed file's size and hash are compared where the file itself is
            # byte-identical; otherwise its own comparison above says whether it differs.
            base_a, base_b = os.path.dirname(pa), os.path.dirname(pb)
            for k in set(ja.get("files", {})) & set(jb.get("files", {})):
                fa_, fb_ = os.path.join(base_a, k), os.path.join(base_b, k)
                if not (os.path.exists(fa_) and os.path.exists(fb_) and open(fa_, "rb").read() == open(fb_, "rb").read()):
                    ja["files"][k] = jb["files"][k] = "(compared as a file)"
        return "same but timings", diffs(strip(ja), strip(jb), "")
    if name == "convergence.csv":
        ra = [r[:2] for r in csv.reader(io.StringIO(ba.decode()))]
        rb = [r[:2] for r in csv.reader(io.StringIO(bb.decode()))]
        return "same but timings", ([] if ra == rb else ["iteration/residual columns differ"])
    if name.endswith(".md"):
        # A markdown table's timing columns (header `seconds` or `solve [s]`) are masked.
        def mask(lines):
            out, timing = [], []
            for l in lines:
                c = l.split("|")
                if l.startswith("|") and not l.startswith("|---"):
                    if any(h.strip() in ("seconds", "solve [s]") for h in c):
                        timing = [i for i, h in enumerate(c) if h.strip() in ("seconds", "solve [s]")]
                    elif timing and len(c) > max(timing):
                        for i in timing:
                            c[i] = " <timing> "
                elif not l.startswith("|"):
                    timing = []
                out.append("|".join(c))
            return out
        ma_, mb_ = mask(ba.decode().splitlines()), mask(bb.decode().splitlines())
        return "same but timings", [f"line {i+1}: {x!r} vs {y!r}" for i, (x, y) in enumerate(zip(ma_, mb_)) if x != y] + ([] if len(ma_) == len(mb_) else ["length differs"])
    return "differs", ["bytes differ"]

def main(a, b):
    fa = sorted(os.path.relpath(os.path.join(r, f), a) for r, _, fs in os.walk(a) for f in fs)
    fb = sorted(os.path.relpath(os.path.join(r, f), b) for r, _, fs in os.walk(b) for f in fs)
    bad = 0
    counts = {}
    for rel in sorted(set(fa) ^ set(fb)):
        print(f"ONLY IN {'A' if rel in fa else 'B'}: {rel}"); bad += 1
    for rel in sorted(set(fa) & set(fb)):
        if rel.startswith("figures/") or rel == "report.html" or "/figures/" in rel:
            st, d = ("figure/report (not compared: drawn from the timings too)", [])
            if open(os.path.join(a, rel), "rb").read() == open(os.path.join(b, rel), "rb").read():
                st = "identical"
        else:
            st, d = cmp_file(os.path.join(a, rel), os.path.join(b, rel), rel)
        if d:
            print(f"DIFF {rel}:"); [print("   ", x) for x in d[:20]]; bad += 1
            st = "DIFFERENT"
        counts[st] = counts.get(st, 0) + 1
    print(f"{len(set(fa) & set(fb))} files compared:", counts)
    print("RESULT:", "identical, timings aside" if bad == 0 else f"{bad} files differ")
    return 1 if bad else 0

if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
