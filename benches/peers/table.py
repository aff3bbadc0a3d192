#!/usr/bin/env python3
"""The peer benchmark's table (benches/peers/run writes the inputs).

Reads OUT/runs/ (every renderer's JSON per round, the reference, the depth
errors, the Octant tree's memory, the machine) and OUT/depth/, keeps the
fastest frame of each configuration over the rounds, and writes OUT/peers.md
(the markdown table) and OUT/peers.json (every figure, every round), printing
the table. Checks that the renderers agree where they must: each hit fraction
within 2 points of the reference's, every renderer's depth the same at 1 and 2
threads, and depth errors of the expected size (below 0.1 voxel at the median
for the meshes and level sets, below 3 voxels for Octant's voxel hits); exits
1 when one fails. Standard library only.

Usage: table.py OUT [--quick]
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




ref = load(os.path.join(runs, "reference.json"))
info = load(os.path.join(runs, "octant-info.json"))
info_surface = load(os.path.join(runs, "octant-surface-info.json"))
errors = {e["renderer"]: e for e in lines(os.path.join(runs, "errors.jsonl"))}
with open(os.path.join(runs, "machine.txt")) as f:
    machine = f.read()

# frames[(renderer, mode, threads)] = list of per-round records
frames = {}
meta = {}
for path in sorted(glob.glob(os.path.join(runs, "r*-*.json*"))):
    if "-spheres-" in os.path.basename(path):
        continue  # the second scene's (spheres_table.py)
    rnd = int(re.match(r"r(\d+)-", os.path.basename(path)).group(1))
    if path.endswith(".jsonl"):
        for rec in lines(path):
            key = (rec["renderer"], rec["mode"], rec["threads"])
            frames.setdefault(key, []).append((rnd, rec["seconds"], rec["hits"]))
            meta[rec["renderer"]] = rec
    else:
        rec = load(path)
        fr = rec["frame"]
        # The mode from the file name: the schedule, `+surface` with the
        # surface channel.
        mode = re.match(r"r\d+-octant-(.+)-t\d+\.json$", os.path.basename(path)).group(1)
        key = ("octant+surface" if mode.endswith("+surface") else "octant", mode, fr["threads"])
        frames.setdefault(key, []).append((rnd, fr["seconds"], fr["hits"]))
        meta[key[0]] = rec

w, h = meta["embree"]["width"], meta["embree"]["height"]
pixels = w * h
n = meta["embree"]["n"]
MB = 1e6
memory = {
    "octant": (info["memory"]["total"], f"{info['memory']['total'] / MB:.1f} tree"),
    "octant+surface": (
        info_surface["memory"]["total"],
        f"{info_surface['memory']['total'] / MB:.1f} tree (surface {info_surface['memory']['surface'] / MB:.1f})",
    ),
    "embree": (
        meta["embree"]["mesh_bytes"] + meta["embree"]["embree_bytes"],
        f"{meta['embree']['mesh_bytes'] / MB:.1f} mesh + {meta['embree']['embree_bytes'] / MB:.1f} BVH",
    ),
    "openvdb": (meta["openvdb"]["grid_bytes"], f"{meta['openvdb']['grid_bytes'] / MB:.1f} grid"),
}
rows = [
    ("octant", "full", "Octant `--schedule full`", "octant-full"),
    ("octant", "exact", "Octant `--schedule exact`", "octant-exact"),
    ("octant", "full+scalar", "Octant full, scalar path (`OCTANT_SIMD=scalar`)", "octant-full+scalar"),
    ("octant+surface", "full+surface", "Octant full, surface channel", "octant-full+surface"),
    ("octant+surface", "exact+surface", "Octant exact, surface channel", "octant-exact+surface"),
    ("embree", "x1", "Embree `rtcIntersect1`", "embree-x1"),
    ("embree", "x8", "Embree `rtcIntersect8` (4x2)", "embree-x8"),
    ("embree", "x16", "Embree `rtcIntersect16` (4x4)", "embree-x16"),
    ("openvdb", "LevelSetRayIntersector", "OpenVDB `LevelSetRayIntersector`", "openvdb"),
]
threads = sorted({k[2] for k in frames})

table = []
records = []
failures = []
for t in threads:
    base = min(s for _, s, _ in frames[("octant", "full", t)])
    for r, mode, label, dname in rows:
        rec = frames[(r, mode, t)]
        best = min(s for _, s, _ in rec)
        hits = rec[0][2]
        e = errors[f"{dname}-t{t}"]
        records.append(
            {
                "renderer": r,
                "mode": mode,
                "threads": t,
                "seconds": best,
                "rounds": [{"round": rn, "seconds": s, "hits": hh} for rn, s, hh in rec],
                "mrays_per_s": pixels / best / 1e6,
                "time_over_octant_full": best / base,
                "hit_fraction": hits / pixels,
                "memory_bytes": memory[r][0],
                "memory": memory[r][1],
                "error_voxels": e,
            }
        )
        table.append(
            f"| {label} | {t} | {best:.3f} | {pixels / best / 1e6:.2f} | {best / base:.2f}x | "
            f"{100 * hits / pixels:.2f} | {memory[r][1]} | {e['mean']:.3f} | {e['p50']:.3f} | {e['p90']:.3f} | "
            f"{e['p99']:.3f} | {e['max']:.3g} | {100 * e['silhouette_mismatch']:.3f} |"
        )
        if any(hh != hits for _, _, hh in rec):
            failures.append(f"{label}, {t} threads: the hit count changed between rounds")
        if abs(hits / pixels - ref["hits"] / ref["rays"]) > 0.02:
            failures.append(f"{label}, {t} threads: hit fraction {hits / pixels:.4f}, reference {ref['hits'] / ref['rays']:.4f}")
        # Voxel hits are off by about a voxel; the surface planes, meshes
        # and level sets by a small fraction of one.
        limit = 3.0 if r == "octant" else 0.1
        if not e["p50"] < limit:
            failures.append(f"{label}, {t} threads: median depth error {e['p50']} voxels (expected < {limit})")


def same(a, b):
    return same_depth(out, a, b)


for _, _, label, dname in rows:
    for t in threads[1:]:
        if not same(f"{dname}-t{threads[0]}", f"{dname}-t{t}"):
            failures.append(f"{label}: depth at {t} threads differs from {threads[0]} thread(s)")
exact_equals_full = (
    same(f"octant-exact-t{threads[0]}", f"octant-full-t{threads[0]}")
    and same(f"octant-exact+surface-t{threads[0]}", f"octant-full+surface-t{threads[0]}")
    and same(f"octant-full+scalar-t{threads[0]}", f"octant-full-t{threads[0]}")
)
packets_equal_x1 = {m: same(f"embree-{m}-t{threads[0]}", f"embree-x1-t{threads[0]}") for m in ("x8", "x16")}

head = (
    f"| renderer | threads | frame s | Mrays/s | time / Octant full | hits % | memory MB | "
    f"depth error mean | p50 | p90 | p99 | max | silhouette mismatches % |\n"
    + "|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"
)
rounds = max(rn for rec in frames.values() for rn, _, _ in rec)
notes = (
    f"{w}x{h} primary rays ({pixels:,}), samples {n}^3, fastest of {rounds} interleaved round(s); "
    f"depth errors in voxels of 1/{n} against the reference ({ref['rays']:,} rays, every 4th pixel in x and y; "
    f"reference hits {100 * ref['hits'] / ref['rays']:.2f} %); Octant tree {info['nodes']['leaves']:,} "
    f"leaves at depth {info['depth']}; Embree mesh {meta['embree']['triangles']:,} triangles, "
    f"{meta['embree']['vertices']:,} vertices; OpenVDB level set {meta['openvdb']['active_voxels']:,} active voxels. "
    f"Octant exact and scalar-path depth == full depth: {exact_equals_full}; Embree packet depths == rtcIntersect1's: "
    + ", ".join(f"{m} {v}" for m, v in packets_equal_x1.items())
    + "."
)
md = head + "\n" + "\n".join(table) + "\n\n" + notes + "\n"
with open(os.path.join(out, "peers.md"), "w") as f:
    f.write(md)
with open(os.path.join(out, "peers.json"), "w") as f:
    json.dump(
        {
            "quick": quick,
            "width": w,
            "height": h,
            "samples": n,
            "machine": machine,
            "reference": ref,
            "octant_info": info,
            "embree_build": {
                k: meta["embree"][k]
                for k in ("sample_seconds", "mesh_seconds", "bvh_seconds", "vertices", "triangles", "mesh_bytes",
                          "embree_bytes", "embree_peak_bytes")
            },
            "openvdb_build": {k: meta["openvdb"][k] for k in ("sample_seconds", "level_set_seconds", "grid_bytes", "active_voxels")},
            "octant_build_seconds": meta["octant"]["build_seconds"],
            "exact_depth_equals_full": exact_equals_full,
            "embree_packet_depth_equals_x1": packets_equal_x1,
            "rows": records,
            "failures": failures,
        },
        f,
        indent=1,
    )
print(md)
print(machine)
if failures:
    print("FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
    sys.exit(1)
print("checks passed: hit fractions, depth errors, thread-count independence")
