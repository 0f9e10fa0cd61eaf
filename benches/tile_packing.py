#!/usr/bin/env python3
"""Tile the peers' 2676-disk packing nx x ny times and write a packing CSV and a scene.

usage: tile_packing.py PACKING.csv META.json NX NY OUT_DIR LAW [--order file|sorted]
                       [--tiling mirror|shift]

The packing fills [0, W] x [0, H] (W = 0.35 m, H = the meta's top wall). Copy (i, j) is placed
at (i W, j H). With `--tiling mirror` (default) every other copy is mirrored (x -> W - x for odd
i, y -> H - y for odd j), so each particle that touched an inner wall line meets its own mirror
image there head-on: every wall contact becomes a particle contact, the tiling is as close to
rest as the packing itself, and the contact density and the dynamics are those of the 2.7k
sample. With `--tiling shift` the copies are only shifted: particles of neighbouring copies
meet at random points of the seams, where many lose the support the wall gave them; the sample
then relaxes (5x2: 45k contacts at step 100, 25k at step 1100, about 160 ending and 110-160
starting per step; the mirrored tiling keeps 51.7k with about 2 ending per step), which makes it a
stress test of contact churn, not of scale. Walls enclose the whole tiling; the top wall moves down at 5 mm/s as in the peer benchmark. `--order sorted` writes the particles
in cell order (rows of 2 r_max cells, the order a locality sort would give); `file` (default)
keeps the copies one after another with the file's random order inside each copy.
The scene mirrors scenes/bench_packing_2676_<LAW>.ron (same laws and dt), so particle-steps/s
are comparable with the 2.7k figure.
"""
import json
import sys
from pathlib import Path


def main():
    args = sys.argv[1:]
    order = "file"
    tiling = "mirror"
    if "--tiling" in args:
        k = args.index("--tiling")
        tiling = args[k + 1]
        del args[k : k + 2]
    if tiling not in ("mirror", "shift"):
        sys.exit(f"--tiling: expected mirror or shift, got {tiling}")
    if "--order" in args:
        k = args.index("--order")
        order = args[k + 1]
        del args[k : k + 2]
    packing, meta, nx, ny, out, law = args
    nx, ny = int(nx), int(ny)
    W = 0.35
    H = json.load(open(meta))["walls_m"]["top_y"]
    rows = []
    with open(packing) as f:
        next(f)
        for line in f:
            _, x, y, r = line.strip().split(",")
            rows.append((float(x), float(y), float(r)))
    def place(v, k, size):
        return k * size + (size - v if tiling == "mirror" and k % 2 else v)

    disks = [
        (place(x, i, W), place(y, j, H), r) for j in range(ny) for i in range(nx) for (x, y, r) in rows
    ]
    if order == "sorted":
        cell = 2.0 * max(r for _, _, r in rows)
        disks.sort(key=lambda d: (int(d[1] / cell), int(d[0] / cell), d[0], d[1]))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = f"tiled_{nx}x{ny}_{order}" + ("_shift" if tiling == "shift" else "")
    with open(out / f"{name}.csv", "w") as f:
        f.write("id,x,y,radius\n")
        for k, (x, y, r) in enumerate(disks):
            f.write(f"{k + 1},{x!r},{y!r},{r!r}\n")
    base = (Path(__file__).resolve().parent.parent / "scenes" / f"bench_packing_2676_{law}.ron").read_text()
    Wt, Ht = nx * W, ny * H
    walls = f"""walls: List([
        (name: "left",   center: (0.0, {Ht / 2!r}),  normal: (1.0, 0.0),  length: {Ht!r}, material: "wall"),
        (name: "right",  center: ({Wt!r}, {Ht / 2!r}), normal: (-1.0, 0.0), length: {Ht!r}, material: "wall"),
        (name: "bottom", center: ({Wt / 2!r}, 0.0),     normal: (0.0, 1.0),  length: {Wt!r},     material: "wall"),
        (name: "top",    center: ({Wt / 2!r}, {Ht!r}), normal: (0.0, -1.0), length: {Wt!r},    material: "wall",
         drive: Velocity((0.0, -0.005))),
    ]),"""
    start = base.index("walls: List([")
    end = base.index("]),", start) + 3
    scene = base[:start] + walls + base[end:]
    pstart = scene.index("particles: Packing(")
    pend = scene.index("),", pstart) + 2
    scene = scene[:pstart] + f'particles: Packing(file: "{name}.csv", material: "aluminium"),' + scene[pend:]
    scene = scene.replace(f'name: "bench_packing_2676_{law}"', f'name: "{name}_{law}"', 1)
    (out / f"{name}_{law}.ron").write_text(scene)
    print(out / f"{name}_{law}.ron", len(disks))


if __name__ == "__main__":
    main()
