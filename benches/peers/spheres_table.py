#!/usr/bin/env python3
"""The peer benchmark's second table: the seeded spheres (issue 29).

Reads OUT/runs/ (spheres-reference.json, the r<round>-spheres-*.json[l] frames
of Embree's sphere primitive and of Octant, spheres-errors.jsonl) and
OUT/depth/, keeps the fastest frame of each configuration over the rounds,
and writes OUT/spheres.md and OUT/spheres.json, printing the table. Checks
that each hit fraction lies within 2 points of the exact reference's, that
every renderer's depth is the same at 1 and 2 threads, and that Octant's
exact schedule's depth equals full tracing's; exits 1 when one fails.
Standard library only.

Usage: spheres_table.py OUT [--quick]
"""

import glob
import json
import os
import re
import sys

from tablelib import lines, load, same_depth

out = sys.argv[1]
quick = "--quick" in sys.argv[2:]
runs = os.path.join(out, "runs")



ref = lines(os.path.join(runs, "spheres-reference.json"))[0]
errors = {e["renderer"]: e for e in lines(os.path.join(runs, "spheres-errors.jsonl"))}
frames = {}
meta = {}
for path in sorted(glob.glob(os.path.join(runs, "r*-spheres-*.json*"))):
    rnd = int(re.match(r"r(\d+)-", os.path.basename(path)).group(1))
    if path.endswith(".jsonl"):
        for rec in lines(path):
            frames.setdefault(("embree", rec["mode"], rec["threads"]), []).append((rnd, rec["seconds"], rec["hits"]))
            meta["embree"] = rec
    else:
        rec = load(path)
        fr = rec["frame"]
        mode = re.match(r"r\d+-spheres-octant-(.+)-t\d+\.json$", os.path.basename(path)).group(1)
        frames.setdefault(("octant", mode, fr["threads"]), []).append((rnd, fr["seconds"], fr["hits"]))
        meta["octant"] = rec

w, h = meta["embree"]["width"], meta["embree"]["height"]
pixels = w * h
rows = [
    ("octant", "full", "Octant `--schedule full` (packets)", "spheres-octant-full"),
    ("octant", "exact", "Octant `--schedule exact`", "spheres-octant-exact"),
    ("octant", "full+scalar", "Octant full, scalar path", "spheres-octant-full+scalar"),
    ("embree", "x1", "Embree spheres `rtcIntersect1`", "spheres-embree-x1"),
    ("embree", "x8", "Embree spheres `rtcIntersect8` (4x2)", "spheres-embree-x8"),
    ("embree", "x16", "Embree spheres `rtcIntersect16` (4x4)", "spheres-embree-x16"),
]
threads = sorted({k[2] for k in frames})
table, records, failures = [], [], []
for t in threads:
    base = min(s for _, s, _ in frames[("octant", "full", t)])
    for r, mode, label, dname in rows:
        rec = frames[(r, mode, t)]
        best = min(s for _, s, _ in rec)
        hits = rec[0][2]
        e = errors[f"{dname}-t{t}"]
        records.append({"renderer": r, "mode": mode, "threads": t, "seconds": best, "hit_fraction": hits / pixels,
                        "time_over_octant_full": best / base, "error_voxels": e,
                        "rounds": [{"round": rn, "seconds": s, "hits": hh} for rn, s, hh in rec]})
        table.append(
            f"| {label} | {t} | {best:.3f} | {pixels / best / 1e6:.2f} | {best / base:.2f}x | {100 * hits / pixels:.2f} | "
            f"{e['p50']:.3f} | {e['p99']:.3f} | {e['max']:.3g} | {100 * e['silhouette_mismatch']:.3f} |"
        )
        if abs(hits / pixels - ref["hits"] / ref["rays"]) > 0.02:
            failures.append(f"{label}, {t} threads: hit fraction {hits / pixels:.4f}, reference {ref['hits'] / ref['rays']:.4f}")


def same(a, b):
    return same_depth(out, a, b)


for _, _, label, dname in rows:
    for t in threads[1:]:
        if not same(f"{dname}-t{threads[0]}", f"{dname}-t{t}"):
            failures.append(f"{label}: depth at {t} threads differs from {threads[0]} thread(s)")
for other in ("spheres-octant-exact", "spheres-octant-full+scalar"):
    if not same(f"{other}-t{threads[0]}", f"spheres-octant-full-t{threads[0]}"):
        failures.append(f"{other}: depth differs from Octant full tracing's")

head = ("| renderer | threads | frame s | Mrays/s | time / Octant full | hits % | depth error p50 | p99 | max | "
        "silhouette mismatches % |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
rounds = max(rn for rec in frames.values() for rn, _, _ in rec)
notes = (f"{w}x{h} primary rays, {meta['embree']['spheres']:,} seeded spheres (radii spread 4x), fastest of {rounds} "
         f"interleaved round(s); depth errors in voxels (the tree's cells) against the exact ray-sphere "
         f"reference in double ({ref['rays']:,} rays, every 4th pixel; reference hits {100 * ref['hits'] / ref['rays']:.2f} %). "
         f"Octant's hits are on its surface planes (the `Plane8` channel), Embree's on the exact spheres. Octant exact and scalar-path depth == full depth: "
         f"{not any('differs from Octant' in f for f in failures)}.")
md = head + "\n" + "\n".join(table) + "\n\n" + notes + "\n"
with open(os.path.join(out, "spheres.md"), "w") as f:
    f.write(md)
with open(os.path.join(out, "spheres.json"), "w") as f:
    json.dump({"quick": quick, "width": w, "height": h, "reference": ref, "rows": records, "failures": failures}, f, indent=1)
print(md)
if failures:
    print("FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
    sys.exit(1)
print("spheres checks passed: hit fractions, thread-count independence, exact == full")
