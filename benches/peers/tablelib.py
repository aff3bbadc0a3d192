"""What the peer benchmark's two table scripts (table.py, spheres_table.py)
share: reading the runs' JSON and comparing depth files. Standard library
only."""

import json
import os


def lines(path):
    """The JSON objects of a file of one object a line."""
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]


def load(path):
    """One JSON document."""
    with open(path) as f:
        return json.load(f)


def same_depth(out, a, b):
    """Whether OUT/depth/A.f32 and OUT/depth/B.f32 hold the same bytes."""
    with open(os.path.join(out, "depth", a + ".f32"), "rb") as f, open(os.path.join(out, "depth", b + ".f32"), "rb") as g:
        return f.read() == g.read()
