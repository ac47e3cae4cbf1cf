#!/usr/bin/python3
"""Shared helpers of the biaxial plotting scripts (plot_biaxial.py, sweep_report.py).

  reading     read_series (series.csv), read_summary / read_flat_toml (summary.toml,
              parameters.toml), read_pdf_csv (pdf_fn.csv, pdf_ft.csv), read_snapshot
              (snapshots/*.h5, contact/snapshot.hpp), list_snapshots
  analysis    grouped_contacts (an ss pair = one contact), network (floating particles
              found as in experiments/granular/analysis.hpp), pdf_fit_lines, spearman, linear_fit
  drawing     draw_packing (true particle shapes + force network), plot_force_pdf
  writing     write_png (savefig to a temporary name in the same folder, then os.replace)
  style       apply_style, TYPE_COLORS, TYPE_NAMES, eta_color

Conventions: series.csv's eps_p > 0 is contraction; dilation is plotted as -eps_p.
Forces: f = r / time_step; contact n points from body_j to body_i and the force acts on i.
Run with /usr/bin/python3 (matplotlib, numpy, h5py).
"""
import csv
import math
import os
import re
import sys
import tempfile

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

# ------------------------------------------------------------------------------ style
TYPE_NAMES = ("cc", "cs", "ss")
TYPE_LABELS = {"cc": "cap-cap (cc)", "cs": "cap-side (cs)", "ss": "side-side (ss)"}
TYPE_COLORS = {"cc": "#1f77b4", "cs": "#ff7f0e", "ss": "#2ca02c"}
STRONG_COLOR = "black"
WEAK_COLOR = "#d62728"
PARTICLE_FILL = "#d9d9d9"
PARTICLE_EDGE = "#7f7f7f"
FLOATING_FILL = "white"
WALL_COLOR = "#404040"
PAPER_STYLE = dict(marker="*", ms=11, mfc="none", mec="black", ls="none", mew=1.0)
ETA_CMAP = "viridis"
ETA_RANGE = (0.0, 0.7)   # the paper's range; eta_color maps it onto 0 .. 0.9 of the map
DPI = 130


def apply_style():
    plt.rcParams.update({
        "font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 8,
        "xtick.labelsize": 9, "ytick.labelsize": 9, "axes.grid": True, "grid.alpha": 0.3,
        "lines.linewidth": 1.4, "lines.markersize": 5, "figure.dpi": 100,
        "legend.framealpha": 0.85,
    })


def eta_color(eta):
    lo, hi = ETA_RANGE
    x = 0.9 * min(max((eta - lo) / (hi - lo), 0.0), 1.0)
    return plt.get_cmap(ETA_CMAP)(x)


def warn(message):
    print("warning: %s" % message, file=sys.stderr)


# ---------------------------------------------------------------------------- writing
def _temporary_beside(path):
    """A temporary file in path's folder, readable as a file created there would be
    (mkstemp makes it owner-only; the umask applies, as for open())."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    mask = os.umask(0)
    os.umask(mask)
    os.fchmod(fd, 0o666 & ~mask)
    return fd, tmp


def write_png(fig, path):
    """Saves fig as PNG at path atomically (temporary file in the same folder, then
    os.replace) and closes it. Returns path."""
    fd, tmp = _temporary_beside(path)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight", format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def write_text(path, text):
    """Writes a text file atomically."""
    fd, tmp = _temporary_beside(path)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


# ---------------------------------------------------------------------------- reading
class InputError(Exception):
    """Unreadable or missing input; the message names the path."""


def _number(text):
    try:
        return float(text)
    except ValueError:
        return float("nan")


def read_series(path):
    """series.csv -> dict column -> numpy float array (rows in file order). Raises
    InputError when the file is missing, has no header or no data row."""
    if not os.path.isfile(path):
        raise InputError("%s: no such file" % path)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise InputError("%s: %s" % (path, e.strerror or e))
    if not rows or not rows[0]:
        raise InputError("%s: empty file (no header)" % path)
    header = [h.strip() for h in rows[0]]
    data = [r for r in rows[1:] if len(r) == len(header)]
    if not data:
        raise InputError("%s: no data rows" % path)
    for need in ("eps_q", "q_over_p"):
        if need not in header:
            raise InputError("%s: no column %s" % (path, need))
    columns = {h: np.array([_number(r[k]) for r in data]) for k, h in enumerate(header)}
    return columns


def _toml_value(text):
    text = text.strip()
    if text.startswith('"'):
        end = text.rfind('"')
        s = text[1:end] if end > 0 else text[1:]
        return bytes(s, "utf-8").decode("unicode_escape") if "\\" in s else s
    # strip a trailing comment
    if "#" in text:
        text = text.split("#", 1)[0].strip()
    if text == "true":
        return True
    if text == "false":
        return False
    t = text.replace("_", "")
    try:
        if re.fullmatch(r"[+-]?\d+", t):
            return int(t)
        return float(t)  # also nan, inf, +inf, -inf
    except ValueError:
        return text


def read_flat_toml(path):
    """A flat `key = value` file (the TOML subset of summary.toml / parameters.toml):
    numbers, true/false and "strings"; comments and [tables] are skipped. Returns a dict,
    or None when the file does not exist."""
    if not os.path.isfile(path):
        return None
    out = {}
    with open(path) as f:
        for number, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#") or s.startswith("["):
                continue
            if "=" not in s:
                warn("%s:%d: not a key = value line, skipped" % (path, number))
                continue
            key, value = s.split("=", 1)
            out[key.strip().strip('"')] = _toml_value(value)
    return out


def read_summary(run_dir):
    return read_flat_toml(os.path.join(run_dir, "summary.toml"))


def summary_value(summary, key, default=float("nan")):
    """The number under key, else key + '.mean', else default (NaN)."""
    if not summary:
        return default
    for k in (key, key + ".mean"):
        v = summary.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
    return default


def read_pdf_csv(path):
    """pdf_fn.csv / pdf_ft.csv (centre,density,count) -> dict of arrays, or None."""
    if not os.path.isfile(path):
        return None
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    try:
        return {k: np.array([_number(r[k]) for r in rows]) for k in ("centre", "density", "count")}
    except KeyError:
        warn("%s: expected columns centre,density,count" % path)
        return None


def _strings(ds):
    return [v.decode() if isinstance(v, bytes) else str(v) for v in ds[...]]


def read_snapshot(path):
    """Reads what the pictures need from a snapshot (contact/snapshot.hpp). Raises
    InputError naming the path."""
    import h5py
    if not os.path.isfile(path):
        raise InputError("%s: no such file" % path)
    try:
        with h5py.File(path, "r") as f:
            b, c = f["bodies"], f["contacts"]
            snap = {"path": path}
            snap["bodies"] = {k: b[k][...] for k in ("shape", "x", "y", "theta", "radius", "half_length")}
            if "contacts" in f and "body_i" in c:
                snap["contacts"] = {k: c[k][...] for k in
                                    ("body_i", "body_j", "px", "py", "nx", "ny", "rn", "rt", "type", "group")}
            else:
                snap["contacts"] = {k: np.zeros(0) for k in
                                    ("body_i", "body_j", "px", "py", "nx", "ny", "rn", "rt", "type", "group")}
            snap["time_step"] = float(f["options/time_step"][0])
            snap["time"] = float(f["clock/time"][0]) if "clock/time" in f else float("nan")
            snap["step"] = int(f["clock/step"][0]) if "clock/step" in f else -1
            meta = {}
            if "metadata" in f and "keys" in f["metadata"]:
                meta = dict(zip(_strings(f["metadata/keys"]), _strings(f["metadata/values"])))
            snap["metadata"] = meta
            friction = f["options/friction"][...] if "options/friction" in f else None
            snap["friction"] = float(friction[0, 0]) if friction is not None and friction.size else 0.5
    except InputError:
        raise
    except Exception as e:  # h5py raises OSError/KeyError for bad files
        raise InputError("%s: not a readable nscd snapshot (%s)" % (path, e))
    if snap["time_step"] <= 0:
        raise InputError("%s: /options/time_step <= 0" % path)
    return snap


def read_metadata(path):
    """/metadata of a snapshot as a dict of strings ({} when unreadable or absent)."""
    import h5py
    try:
        with h5py.File(path, "r") as f:
            if "metadata" in f and "keys" in f["metadata"]:
                return dict(zip(_strings(f["metadata/keys"]), _strings(f["metadata/values"])))
    except Exception:
        pass
    return {}


def list_snapshots(run_dir):
    """snapshots/*.h5 of a run, in increasing eps_q (compacted.h5 first)."""
    folder = os.path.join(run_dir, "snapshots")
    if not os.path.isdir(folder):
        return []
    def key(name):
        m = re.search(r"eps_q_([0-9.]+)\.h5$", name)
        return (1, float(m.group(1).rstrip("."))) if m else (0, 0.0)
    names = [n for n in os.listdir(folder) if n.endswith(".h5") and not n.startswith(".")]
    return [os.path.join(folder, n) for n in sorted(names, key=key)]


def run_label(run_dir, summary=None, parameters=None):
    """'eta = 0.30, N = 150, seed 1' from the summary or parameters.toml."""
    src = summary or parameters or read_flat_toml(os.path.join(run_dir, "parameters.toml")) or {}
    parts = []
    if "eta" in src:
        parts.append(r"$\eta$ = %.2f" % float(src["eta"]))
    if "particles" in src:
        parts.append("N = %d" % int(src["particles"]))
    if "seed" in src:
        parts.append("seed %s" % src["seed"])
    return ", ".join(parts) if parts else os.path.basename(os.path.abspath(run_dir))


# ------------------------------------------------------------------------ statistics
def spearman(x, y):
    """Spearman rank correlation (average ranks for ties); NaN with < 3 points or a
    constant sequence."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3:
        return float("nan")

    def ranks(v):
        order = np.argsort(v, kind="mergesort")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for value in np.unique(v):
            same = v == value
            r[same] = r[same].mean()
        return r

    rx, ry = ranks(x), ranks(y)
    if np.std(rx) == 0 or np.std(ry) == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def linear_fit(x, y):
    """Least squares y = a + b x: returns (a, b, R^2); NaNs with < 2 points."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 2 or np.ptp(x) == 0:
        return float("nan"), float("nan"), float("nan")
    b, a = np.polyfit(x, y, 1)
    ss_res = float(np.sum((y - (a + b * x)) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    return float(a), float(b), r2


# ------------------------------------------------------------------------------ forces
def grouped_contacts(snap):
    """One entry per contact, an ss pair's points summed (experiments/granular/analysis.hpp):
    dict of arrays i, j, type, fx, fy (resultant force on i, N), fn (F . normalised sum of
    normals), px, py (mean point), wall_i, wall_j (bool)."""
    c, b = snap["contacts"], snap["bodies"]
    h = snap["time_step"]
    if len(c["body_i"]) == 0:
        z = np.zeros(0)
        return dict(i=z.astype(int), j=z.astype(int), type=z.astype(int), fx=z, fy=z, fn=z, px=z, py=z,
                    nx=z, ny=z, wall_i=z.astype(bool), wall_j=z.astype(bool))
    nx, ny = c["nx"], c["ny"]
    fx = (c["rn"] * nx - c["rt"] * ny) / h   # t = (-n_y, n_x)
    fy = (c["rn"] * ny + c["rt"] * nx) / h
    group = c["group"].astype(int)
    leaders, inverse = np.unique(group, return_inverse=True)
    n = len(leaders)
    count = np.bincount(inverse, minlength=n).astype(float)

    def gsum(v):
        return np.bincount(inverse, weights=v, minlength=n)

    Fx, Fy = gsum(fx), gsum(fy)
    Nx, Ny = gsum(nx), gsum(ny)
    norm = np.hypot(Nx, Ny)
    norm[norm == 0] = 1.0
    Nx, Ny = Nx / norm, Ny / norm
    # the leader is the group's index; fall back to the first point when it is not a valid index
    lead = np.array([g if 0 <= g < len(group) and group[g] == g else np.argmax(group == g) for g in leaders])
    i, j = c["body_i"][lead].astype(int), c["body_j"][lead].astype(int)
    shape = b["shape"]
    return dict(i=i, j=j, type=c["type"][lead].astype(int), fx=Fx, fy=Fy, fn=Fx * Nx + Fy * Ny,
                px=gsum(c["px"]) / count, py=gsum(c["py"]) / count, nx=Nx, ny=Ny,
                wall_i=shape[i] == 2, wall_j=shape[j] == 2)


def network(snap, g=None, threshold=0.0, min_contacts=2, cascade=False):
    """Force-bearing contacts (fn > threshold * mean fn of all grouped contacts) and
    floating particles (fewer than min_contacts force-bearing contacts: in one pass, the
    paper's definition and experiments/granular/analysis.hpp's default; with cascade=True also
    when the contacts of floating neighbours are taken away, repeatedly), walls kept.
    Returns (g, bearing, in_network, floating) with boolean arrays per grouped contact
    (in_network: force-bearing with no floating end) / per body."""
    if g is None:
        g = grouped_contacts(snap)
    nb = len(snap["bodies"]["shape"])
    is_wall = snap["bodies"]["shape"] == 2
    mean_fn = float(np.mean(np.maximum(g["fn"], 0.0))) if len(g["fn"]) else 0.0
    bearing = g["fn"] > threshold * mean_fn
    active = bearing.copy()
    floating = np.zeros(nb, bool)
    while True:
        deg = np.bincount(g["i"][active], minlength=nb) + np.bincount(g["j"][active], minlength=nb)
        new = (~is_wall) & (~floating) & (deg < min_contacts)
        floating |= new
        active &= ~(floating[g["i"]] | floating[g["j"]])
        if not new.any() or not cascade:
            break
    return g, bearing, active, floating


def radial_forces(snap, g):
    """f_n' = F . n' (n' = branch unit vector from j's centre to i's) for particle
    pairs; f_n for wall contacts (a wall has no centre)."""
    b = snap["bodies"]
    lx = b["x"][g["i"]] - b["x"][g["j"]]
    ly = b["y"][g["i"]] - b["y"][g["j"]]
    ll = np.hypot(lx, ly)
    ll[ll == 0] = 1.0
    f = (g["fx"] * lx + g["fy"] * ly) / ll
    wall = g["wall_i"] | g["wall_j"]
    f[wall] = g["fn"][wall]
    return f


def box_of(snap):
    """(x_min, x_max, y_min, y_max) of the walls' inner faces, or None."""
    b = snap["bodies"]
    w = np.where(b["shape"] == 2)[0]
    xs, ys = [], []
    for k in w:
        vertical = abs(math.cos(b["theta"][k])) < 1e-6
        (xs if vertical else ys).append((b["x"][k] if vertical else b["y"][k], b["radius"][k]))
    if len(xs) != 2 or len(ys) != 2:
        return None
    xs.sort()
    ys.sort()
    return (xs[0][0] + xs[0][1], xs[1][0] - xs[1][1], ys[0][0] + ys[0][1], ys[1][0] - ys[1][1])


def snapshot_eps_q(snap):
    """eps_q of a snapshot from its box and the h0, l0 of its metadata (NaN when absent)."""
    box = box_of(snap)
    try:
        h0, l0 = float(snap["metadata"]["h0"]), float(snap["metadata"]["l0"])
    except (KeyError, ValueError):
        return float("nan")
    if box is None or h0 <= 0 or l0 <= 0:
        return float("nan")
    h, l = box[3] - box[2], box[1] - box[0]
    return -math.log(h / h0) + math.log(l / l0)


# ----------------------------------------------------------------------------- drawing
def _outline(x, y, theta, r, hl, n_cap=14):
    """Closed outline of an RCR (rectangle 2 hl x 2 r + two half-disks of radius r) or a
    disk (hl = 0), as an (m, 2) array."""
    ux, uy = math.cos(theta), math.sin(theta)
    if hl <= 0:
        a = np.linspace(0, 2 * np.pi, 2 * n_cap + 4, endpoint=False)
        return np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])
    a1 = np.linspace(theta - np.pi / 2, theta + np.pi / 2, n_cap)
    a2 = a1 + np.pi
    c1 = (x + hl * ux, y + hl * uy)
    c2 = (x - hl * ux, y - hl * uy)
    p1 = np.column_stack([c1[0] + r * np.cos(a1), c1[1] + r * np.sin(a1)])
    p2 = np.column_stack([c2[0] + r * np.cos(a2), c2[1] + r * np.sin(a2)])
    return np.vstack([p1, p2])


def _wall_outline(x, y, theta, r, hl):
    ux, uy = math.cos(theta), math.sin(theta)
    vx, vy = -uy, ux
    return np.array([[x + s * hl * ux + t * r * vx, y + s * hl * uy + t * r * vy]
                     for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


def draw_packing(ax, snap, mode="types", max_width_fraction=0.6, title=None):
    """Draws the particles with their true shapes and the force network on ax.

    mode "types":       every force-bearing contact, coloured by contact type (cc, cs, ss)
    mode "strong_weak": the network after removing floating particles (drawn white), radial
                        forces f_n' (f_n for wall contacts), strong (f > <f>) black, weak red;
                        <f> = mean radial force of the particle-particle network contacts
    A line joins the two particle centres (particle centre to contact point for a wall
    contact); its width is proportional to the force (an ss pair summed: one line),
    the largest force getting max_width_fraction of the mean inscribed particle diameter.
    Returns a dict of counts for the caller's title / report."""
    b = snap["bodies"]
    shape = b["shape"]
    particles = np.where(shape != 2)[0]
    walls = np.where(shape == 2)[0]
    g, bearing, in_net, floating = network(snap)

    box = box_of(snap)
    if box is None:
        xs, ys, rs = b["x"][particles], b["y"][particles], b["radius"][particles] + b["half_length"][particles]
        box = (float(np.min(xs - rs)), float(np.max(xs + rs)), float(np.min(ys - rs)), float(np.max(ys + rs)))
    wall_t = float(np.max(b["radius"][walls])) if len(walls) else 0.0
    margin = 2.2 * wall_t if wall_t > 0 else 0.02 * (box[1] - box[0])
    ax.set_xlim(box[0] - margin, box[1] + margin)
    ax.set_ylim(box[2] - margin, box[3] + margin)
    ax.set_aspect("equal")
    ax.grid(False)
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)

    polys = [_outline(b["x"][k], b["y"][k], b["theta"][k], b["radius"][k], b["half_length"][k]) for k in particles]
    if mode == "strong_weak":
        faces = [FLOATING_FILL if floating[k] else PARTICLE_FILL for k in particles]
    else:
        faces = PARTICLE_FILL
    ax.add_collection(PolyCollection(polys, facecolors=faces, edgecolors=PARTICLE_EDGE, linewidths=0.3, zorder=1))
    if len(walls):
        wp = [_wall_outline(b["x"][k], b["y"][k], b["theta"][k], b["radius"][k], b["half_length"][k]) for k in walls]
        ax.add_collection(PolyCollection(wp, facecolors=WALL_COLOR, edgecolors=WALL_COLOR, linewidths=0.5, zorder=3))

    # segment ends: centre to centre; centre to contact point for wall contacts
    x0 = np.where(g["wall_i"], g["px"], b["x"][g["i"]])
    y0 = np.where(g["wall_i"], g["py"], b["y"][g["i"]])
    x1 = np.where(g["wall_j"], g["px"], b["x"][g["j"]])
    y1 = np.where(g["wall_j"], g["py"], b["y"][g["j"]])

    # points per data unit, from the axes' size in the figure
    fig = ax.figure
    fig.canvas.draw_idle()
    bbox = ax.get_window_extent().transformed(fig.dpi_scale_trans.inverted())
    pts_per_unit = min(bbox.width * 72.0 / (ax.get_xlim()[1] - ax.get_xlim()[0]),
                       bbox.height * 72.0 / (ax.get_ylim()[1] - ax.get_ylim()[0]))
    mean_d = 2.0 * float(np.mean(b["radius"][particles])) if len(particles) else 1.0
    wmax = max(max_width_fraction * mean_d * pts_per_unit, 0.8)

    info = dict(particles=len(particles), floating=int(floating[particles].sum()), drawn=0)
    handles = []
    if mode == "strong_weak":
        f = radial_forces(snap, g)
        sel = in_net
        pp = sel & ~(g["wall_i"] | g["wall_j"])
        mean_f = float(np.mean(f[pp])) if pp.any() else (float(np.mean(f[sel])) if sel.any() else 1.0)
        fmax = float(np.max(np.abs(f[sel]))) if sel.any() else 1.0
        strong = sel & (f > mean_f)
        weak = sel & ~strong
        for mask, color, label in ((weak, WEAK_COLOR, "weak ($f < \\langle f \\rangle$)"),
                                   (strong, STRONG_COLOR, "strong ($f > \\langle f \\rangle$)")):
            if not mask.any():
                continue
            segs = np.stack([np.column_stack([x0[mask], y0[mask]]), np.column_stack([x1[mask], y1[mask]])], axis=1)
            widths = wmax * np.abs(f[mask]) / fmax
            ax.add_collection(LineCollection(segs, linewidths=widths, colors=color, capstyle="round", zorder=4))
            handles.append(Line2D([], [], color=color, lw=2.0, label="%s: %d" % (label, mask.sum())))
        handles.append(Patch(facecolor=FLOATING_FILL, edgecolor=PARTICLE_EDGE, label="floating particle: %d"
                             % info["floating"]))
        info.update(drawn=int(sel.sum()), strong=int(strong.sum()), weak=int(weak.sum()), mean_force=mean_f,
                    weak_fraction=float(weak[pp].sum() / max(pp.sum(), 1)))
    else:
        sel = bearing
        fmax = float(np.max(g["fn"][sel])) if sel.any() else 1.0
        for t, name in enumerate(TYPE_NAMES):
            mask = sel & (g["type"] == t)
            if not mask.any():
                continue
            segs = np.stack([np.column_stack([x0[mask], y0[mask]]), np.column_stack([x1[mask], y1[mask]])], axis=1)
            widths = wmax * g["fn"][mask] / fmax
            ax.add_collection(LineCollection(segs, linewidths=widths, colors=TYPE_COLORS[name], capstyle="round",
                                             zorder=4 + t))
            handles.append(Line2D([], [], color=TYPE_COLORS[name], lw=2.0,
                                  label="%s: %d" % (TYPE_LABELS[name], mask.sum())))
        info.update(drawn=int(sel.sum()))
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=min(len(handles), 3),
                  frameon=False, fontsize=8, handlelength=1.6)
    if title:
        ax.set_title(title)
    return info


def packing_figure(snap, mode, title):
    """A figure sized to the box with draw_packing on it. Returns (fig, info)."""
    box = box_of(snap)
    aspect = (box[3] - box[2]) / (box[1] - box[0]) if box else 1.0
    n = int(np.sum(snap["bodies"]["shape"] != 2))
    width = min(6.5 * max(1.0, math.sqrt(n / 1500.0)), 18.0)   # keep particles a few pixels wide
    fig, ax = plt.subplots(figsize=(width, min(max(width * aspect, 3.0), 12.0) + 0.6))
    info = draw_packing(ax, snap, mode=mode, title=title)
    return fig, info


# ------------------------------------------------------------------------- force pdfs
PDF_MIN_COUNT = 10   # experiments/granular/analysis.hpp PdfFitOptions::min_count


def pdf_fit_lines(pdf, alpha=None, beta=None, min_count=PDF_MIN_COUNT):
    """The paper's laws P = P_above exp(-alpha (f - 1)) for f > 1 and P = P_below f^beta for
    f < 1, as experiments/granular/analysis.hpp fits them (ln density, weighted by the count, bins
    with >= min_count samples). With alpha / beta given (the C++ summary's values) only the
    prefactor is fitted (weighted mean of the residual); else both. Returns a dict with
    alpha, beta, P_above, P_below, f_above (x range), f_below, source."""
    c, d, n = pdf["centre"], pdf["density"], pdf["count"]
    ok = (n >= min_count) & (d > 0) & np.isfinite(d) & (c > 0)
    out = dict(alpha=float("nan"), beta=float("nan"), P_above=float("nan"), P_below=float("nan"),
               f_above=None, f_below=None)
    above, below = ok & (c > 1.0), ok & (c < 1.0)

    def fit(x, y, w, slope):
        if slope is not None and np.isfinite(slope):
            return float(np.sum(w * (y - slope * x)) / np.sum(w)), float(slope)
        if len(x) < 2:
            return float("nan"), float("nan")
        sw = np.sum(w)
        mx, my = np.sum(w * x) / sw, np.sum(w * y) / sw
        sxx = np.sum(w * (x - mx) ** 2)
        if sxx == 0:
            return float("nan"), float("nan")
        s = np.sum(w * (x - mx) * (y - my)) / sxx
        return float(my - s * mx), float(s)

    if above.sum() >= (1 if alpha is not None and np.isfinite(alpha) else 2):
        x = c[above] - 1.0
        a0, s = fit(x, np.log(d[above]), n[above], -alpha if alpha is not None and np.isfinite(alpha) else None)
        out.update(alpha=-s, P_above=math.exp(a0), f_above=(1.0, float(c[above].max())))
    if below.sum() >= (1 if beta is not None and np.isfinite(beta) else 2):
        x = np.log(c[below])
        b0, s = fit(x, np.log(d[below]), n[below], beta if beta is not None and np.isfinite(beta) else None)
        out.update(beta=s, P_below=math.exp(b0), f_below=(float(c[below].min()), 1.0))
    return out


def plot_force_pdf(axes, pdf, fit, color="black", label=None, marker="o", show_fit=True, fit_label=True):
    """Draws one pdf on the (log-linear, log-log) pair of axes, with its fitted laws."""
    c, d, n = pdf["centre"], pdf["density"], pdf["count"]
    ok = (d > 0) & np.isfinite(d)
    used = ok & (n >= PDF_MIN_COUNT)
    for ax in axes:
        ax.plot(c[used], d[used], ls="none", marker=marker, ms=4, color=color, mfc="none", mew=0.9, label=label)
        if (ok & ~used).any():
            ax.plot(c[ok & ~used], d[ok & ~used], ls="none", marker=marker, ms=3, color=color, alpha=0.35,
                    mfc="none", mew=0.7, label=("bins with < %d samples (not fitted)" % PDF_MIN_COUNT)
                    if fit_label else None)
    if not show_fit:
        return
    lab_a = lab_b = None
    if fit_label:
        lab_a = r"$e^{-\alpha(f-1)}$, $\alpha$ = %.2f" % fit["alpha"]
        lab_b = r"$f^{\beta}$, $\beta$ = %.2f" % fit["beta"]
    if fit["f_above"] and np.isfinite(fit["alpha"]):
        x = np.linspace(fit["f_above"][0], fit["f_above"][1], 60)
        for ax in axes:
            ax.plot(x, fit["P_above"] * np.exp(-fit["alpha"] * (x - 1.0)), color=color, lw=1.3, ls="-",
                    label=lab_a)
    if fit["f_below"] and np.isfinite(fit["beta"]):
        x = np.geomspace(fit["f_below"][0], fit["f_below"][1], 60)
        for ax in axes:
            ax.plot(x, fit["P_below"] * x ** fit["beta"], color=color, lw=1.3, ls="--",
                    label=lab_b)


def setup_pdf_axes(axes, xlabel):
    ax_lin, ax_log = axes
    ax_lin.set_yscale("log")
    ax_log.set_xscale("log")
    ax_log.set_yscale("log")
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.set_ylabel("probability density P")
        ax.axvline(1.0, color="0.6", lw=0.8, ls=":")
    ax_lin.set_title("log-linear")
    ax_log.set_title("log-log")
