#!/usr/bin/python3
"""A picture of a packing and its force network from one nscd snapshot.

  plot_packing.py SNAPSHOT.h5 [--out PNG] [--mode types|forces] [--title TEXT]

  --mode types   (default) every force-bearing contact, coloured by contact type
                 (cap-cap, cap-side, side-side)
  --mode forces  the network without floating particles (drawn white), strong forces
                 (above the mean) black, weak ones red

A line joins the two particle centres (centre to contact point for a wall contact), its
width proportional to the normal force (nscd_plots.draw_packing). The box is the walls'
inner faces; an open box (no lid, as `nscd drop` builds) is cut just above the pile.
--out defaults to the snapshot's path with .png. Writes atomically. Exit codes: 0 done,
2 bad input (one line naming it), 3 numpy / h5py / matplotlib missing (one line).
Run with /usr/bin/python3 (matplotlib, numpy, h5py).
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
try:
    import numpy as np
    import h5py  # noqa: F401  (read_snapshot imports it lazily: fail here, in one line)
    import nscd_plots
except ImportError as e:
    print("plot_packing.py: %s: no picture (it needs numpy, h5py and matplotlib: run it with /usr/bin/python3)"
          % e, file=sys.stderr)
    sys.exit(3)

MODES = {"types": "types", "forces": "strong_weak"}


def open_box(snap, _closed_box=nscd_plots.box_of):
    """nscd_plots.box_of, plus boxes without a lid: the side walls' and floor's inner
    faces, the top one mean particle size above the highest particle."""
    box = _closed_box(snap)
    if box is not None:
        return box
    b = snap["bodies"]
    walls = np.where(b["shape"] == 2)[0]
    particles = np.where(b["shape"] != 2)[0]
    if len(particles) == 0:
        return None
    xs, ys = [], []
    for k in walls:
        vertical = abs(math.cos(b["theta"][k])) < 1e-6
        (xs if vertical else ys).append((b["x"][k] if vertical else b["y"][k], b["radius"][k]))
    if len(xs) != 2 or len(ys) != 1:
        return None
    xs.sort()
    size = b["radius"][particles] + b["half_length"][particles]
    top = float(np.max(b["y"][particles] + size)) + 2.0 * float(np.mean(size))
    return (xs[0][0] + xs[0][1], xs[1][0] - xs[1][1], ys[0][0] + ys[0][1], top)


def default_title(snap, info):
    meta = snap["metadata"]
    parts = []
    if meta.get("command") == "drop":
        parts.append("nscd drop:")
    parts.append("%d particles" % info["particles"])
    try:
        eta = float(meta["eta"])
        parts.append((r"(RCR, $\eta$ = %.2f)" % eta) if eta > 0 else "(disks)")
    except (KeyError, ValueError):
        pass
    if math.isfinite(snap["time"]):
        parts.append("t = %.3g s" % snap["time"])
    if snap["step"] >= 0:
        parts.append("(step %d)" % snap["step"])
    head = " ".join(parts)
    return "%s\n%d force-bearing contacts; line width ~ normal force" % (head, info["drawn"])


def main(argv):
    ap = argparse.ArgumentParser(description="A packing and its force network from an nscd snapshot.")
    ap.add_argument("snapshot", help="an nscd snapshot (HDF5)")
    ap.add_argument("--out", help="PNG file (default: the snapshot's path with .png)")
    ap.add_argument("--mode", choices=sorted(MODES), default="types",
                    help="types: colour by contact type (default); forces: strong black, weak red")
    ap.add_argument("--title", help="the figure's title (default: particles, eta, time, contacts)")
    args = ap.parse_args(argv)
    out = args.out or os.path.splitext(args.snapshot)[0] + ".png"
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        print("plot_packing.py: --out: folder %s does not exist" % folder, file=sys.stderr)
        return 2
    try:
        snap = nscd_plots.read_snapshot(args.snapshot)
    except nscd_plots.InputError as e:
        print("plot_packing.py: %s" % e, file=sys.stderr)
        return 2
    if not np.any(snap["bodies"]["shape"] != 2):
        print("plot_packing.py: %s: no particles" % args.snapshot, file=sys.stderr)
        return 2
    nscd_plots.box_of = open_box  # draw_packing / packing_figure look the box up through it
    nscd_plots.apply_style()
    fig, info = nscd_plots.packing_figure(snap, MODES[args.mode], None)
    fig.axes[0].set_title(args.title if args.title is not None else default_title(snap, info))
    nscd_plots.write_png(fig, out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
