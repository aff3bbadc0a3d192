#!/usr/bin/env python3
"""The peer benchmark's second scene: seeded random spheres.

Writes OUT/spheres.ron (the Octant scene: the spheres' union at DEPTH in the
unit cube, stored normals and surface planes (hits on the spheres, not on
the voxels), the iso512 lights, the view of embree_spheres.cpp) and OUT/spheres.txt
(one `x y z r` line per sphere, for embree_spheres.cpp). COUNT spheres with
centres uniform in [0.1, 0.9]^3 and radii uniform in [R, 4R] (a 4x spread),
from a fixed linear congruential sequence seeded with SEED, so every run and
every machine gets the same scene. Standard library only.

Usage: spheres.py OUT COUNT R DEPTH [SEED]
"""

import os
import sys

out, count, r0, depth = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
seed = int(sys.argv[5]) if len(sys.argv) > 5 else 20261225

state = seed


def uniform():
    # 64-bit LCG (Knuth's MMIX constants), top 53 bits as a double in [0, 1).
    global state
    state = (state * 6364136223846793005 + 1442695040888963407) % (1 << 64)
    return (state >> 11) / float(1 << 53)


spheres = []
for _ in range(count):
    c = [0.1 + 0.8 * uniform() for _ in range(3)]
    r = r0 * (1.0 + 3.0 * uniform())
    spheres.append((c, r))

os.makedirs(out, exist_ok=True)
with open(os.path.join(out, "spheres.txt"), "w") as f:
    for c, r in spheres:
        f.write(f"{c[0]!r} {c[1]!r} {c[2]!r} {r!r}\n")
with open(os.path.join(out, "spheres.ron"), "w") as f:
    f.write(f"// {count} seeded random spheres (benches/peers/spheres.py, seed {seed}), radii {r0} to {4 * r0}.\n")
    f.write("Scene(\n    source: Spheres([\n")
    for c, r in spheres:
        f.write(f"        (centre: ({c[0]!r}, {c[1]!r}, {c[2]!r}), radius: {r!r}, colour: (200, 200, 200)),\n")
    f.write("    ]),\n")
    f.write(f"""    depth: {depth},
    form: Shell,
    channels: (normal: Some(Oct16), colour: None, diffuse: false, surface: Some(Plane8)),
    margin: 0.0,
    scene_box: Some((min: (0.0, 0.0, 0.0), max: (1.0, 1.0, 1.0))),
    lighting: Normals,
    lights: [
        (dir: (0.5, -0.6, 0.8), intensity: 0.75),
        (dir: (-0.7, -0.2, 0.3), intensity: 0.3),
    ],
    ambient: 0.2,
    background: (20, 22, 30),
    camera: (eye: (1.5, -0.6, 1.25), target: (0.5, 0.5, 0.5), up: (0.0, 0.0, 1.0), fov_y: 45.0),
    image: (width: 1600, height: 1200),
)
""")
