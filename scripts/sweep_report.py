#!/usr/bin/python3
"""Comparison of an elongation sweep of `nscd biaxial` runs with Azema & Radjai (2010).

A sweep folder holds run folders named eta_E_seed_S (E like 0.30, S an integer), each with
summary.toml (keys: experiments/granular/biaxial_summary.hpp), series.csv, pdf_fn.csv, pdf_ft.csv and
snapshots/. Writes

  SWEEP_DIR/comparison.csv   one row per eta: for every quantity Q of the paper's table
                             (docs/biaxial.md) Q_mean and Q_std (mean and
                             population std over the seeds of each run's residual mean) and
                             Q_rstd (mean over the seeds of each run's residual-state std)
  SWEEP_DIR/comparison.md    the same with the paper's stated values beside ours, whether our
                             trend over eta has the paper's shape (rules written in the file),
                             the linear fits of sin phi* against eta and alpha, the sizes, the
                             quasi-static check of every run (passed or not, and why), and z and
                             the floating fraction under each connectivity definition; with
                             --previous DIR, the verdicts that changed against DIR/comparison.md
                             (an earlier sweep's report), each with the statistic it rests on
  SWEEP_DIR/runs.md          every run folder, finished or not: the strain reached, the steps,
                             the step time and its cost per particle-step, the unconverged
                             steps (from checkpoint.h5). Run on a sweep that is still going,
                             the script reports the runs finished so far and how far the
                             others got.
  SWEEP_DIR/plots/*.png      the paper's figures, and quasi_static_vs_eta.png (the quasi-static
                             check of each run's residual state against its bounds)

usage: sweep_report.py SWEEP_DIR [--network-etas 0.2,0.7] [--previous EARLIER_SWEEP_DIR]

Missing runs or keys: that point is skipped with a warning on stderr. No run at all (or no
SWEEP_DIR): one line on stderr, exit 2.
"""
import argparse
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

import nscd_plots as npl  # noqa: E402
from nscd_plots import TYPE_COLORS, TYPE_NAMES, PAPER_STYLE, eta_color, write_png, write_text  # noqa: E402

PAPER_REF = ("E. Azema and F. Radjai, Stress-strain behavior and geometrical properties of packings "
             "of elongated particles, Phys. Rev. E 81, 051304 (2010)")
RUN_RE = re.compile(r"^eta_(\d+(?:\.\d*)?)_seed_(\d+)$")
NU_STRAINS = ("0.05", "0.10", "0.20", "0.30", "0.40")

# --------------------------------------------------------------------------------------
# The paper's stated values: {eta: value}, with the line of the paper that states them
# (line numbers of the paper's LaTeX source, which is not distributed with nscd; each entry
# quotes the sentence it takes its value from).
PAPER = {
    "z.initial": ({0.0: 4.0, 0.7: 5.6}, 'l. 672-678: "The initial-state value $z=4$ ... $z$ increases to a plateau value of $\\sim 5.6$"'),
    "z": ({0.0: 3.0, 0.7: 5.0}, 'l. 690-692: "In the residual state ... it grows from $3$ to $5$ with $\\eta$"'),
    "z_points.initial": ({0.0: 4.0, 0.7: 5.6}, 'l. 672-678 (the same figures, read as counting both points of a side-side contact)'),
    "z_points": ({0.0: 3.0, 0.7: 5.0}, 'l. 690-692 (the same figures, same reading)'),
    "floating_fraction": ({0.0: 0.17, 0.7: 0.10}, 'l. 660-661: "decreases linearly with $\\eta$ from 17\\% for $\\eta=0$ to 10\\% for $\\eta=0.7$"'),
    "a_c": ({0.0: 0.3, 0.7: 0.7}, 'l. 898: "$a_c$ increases quickly from $0.3$ to $0.7$ with $\\eta$"'),
    "a_c_branch": ({0.7: 0.0}, 'l. 898-899: "after a slight increase, $a_c\'$ declines to nearly $0$ for $\\eta=0.7$"'),
    "a_p": ({0.7: -0.35}, 'l. 625-627: "in the residual state, it becomes nearly independent of $\\eta$. The large absolute value of $a_p$ ($\\sim 0.35$)" (negative, l. 624)'),
    "a_p.initial": ({0.4: 0.0}, 'l. 622: "the particle orientations are isotropic for $\\eta \\leq 0.4$ at the initial state"'),
    "solid_fraction.initial": ({0.4: 0.90}, 'l. 491-492: "solid fractions as large as $0.90$ are reached for $\\eta=0.4$ in the initial state"'),
    "k_cc": ({0.0: 1.0, 0.7: 0.2}, 'l. 1241-1242: "$k_{cc}$ declines with $\\eta$ from 1 (for disks) to $0.2$ for $\\eta=0.7$"'),
    "k_cs": ({0.0: 0.0, 0.7: 0.6}, 'l. 1243: "$k_{cs}$ and $k_{ss}$ increase from $0$ to $0.6$ and to 0.2, respectively"'),
    "k_ss": ({0.0: 0.0, 0.7: 0.2}, 'l. 1243: "$k_{cs}$ and $k_{ss}$ increase from $0$ to $0.6$ and to 0.2, respectively"'),
    "P_c.peak": ({0.0: 3, 0.7: 5}, 'l. 707-708: "For $\\eta=0$, we observe a peak at $c=3$. This peak slides gradually to $c=5$ at $\\eta=0.7$"'),
    "P_c.max": ({0.7: 10}, 'l. 703-704: "The particles can have as many as 10 contact neighbors at $\\eta=0.7$"'),
    "fn.alpha": ({0.0: 1.69, 0.7: 0.88}, 'l. 1152: "decrease with $\\eta$ from $\\alpha^{n\'}(0) \\simeq 1.69$ to $\\alpha^{n\'}({0.7}) \\simeq 0.88$"'),
    "fn.beta": ({0.0: 0.13, 0.7: -0.49}, 'l. 1153: "from $\\beta^{n\'}(0) \\simeq 0.13$ to $\\beta^{n\'}({0.7})\\simeq -0.49$"'),
    "ft.alpha": ({0.0: 1.09, 0.7: 0.73}, 'l. 1171: "from $\\alpha^{t\'}(0) \\simeq 1.09$ to $\\alpha^{t\'}({0.7}) \\simeq 0.73$"'),
    "ft.beta": ({0.0: -0.37, 0.7: -0.73}, 'l. 1172: "from $\\beta^{t\'}(0) \\simeq -0.37$ to $\\beta^{t\'}({0.7})\\simeq -0.73$"'),
    "weak_fraction": ({0.0: 0.60, 0.7: 0.70}, 'l. 1199-1200: "the proportion of weak forces grows from $60\\%$ for $\\eta=0$ to $70\\%$ for $\\eta=0.7$"'),
    "q_ss_over_p": ({0.0: 0.0}, 'l. 1279: "Remarkably, $q_{ss}/p\\simeq0$ for $\\eta<0.4$"'),
    "cross.k_cs_k_cc": ({"eta": 0.4}, 'l. 1244-1245: "Interestingly, $k_{cs}\\simeq k_{cc}$ for $\\eta \\simeq 0.4$"'),
    "cross.q_cs_q_cc": ({"eta": 0.3}, 'l. 1276-1277: "For $\\eta \\simeq 0.3$, $cc$ and $cs$ contacts participate equally to the shear stress"'),
}

# --------------------------------------------------------------------------------------
# The quantities: (id, label, trend, source of the trend). The id is the summary.toml key
# (its .mean for residual averages) or a derived value (P_c.peak, P_c.max).
Q = [
    ("sin_phi", "sin φ* = (q/p)* (series)", "linear_up", "l. 443-449: varies linearly with η (not with α)"),
    ("solid_fraction.initial", "ν initial", "max_0.4", "l. 486-489: maximum at η ≈ 0.4 at all levels of deformation"),
] + [
    ("solid_fraction.at_" + s, "ν at ε_q = " + s, "max_0.4", "l. 486-489") for s in NU_STRAINS
] + [
    ("solid_fraction", "ν residual", "max_0.4", "l. 486-489"),
    ("sin_psi.residual", "sin ψ residual (0 on the ε_p plateau)", "plateau", "l. 474-478: plateau beyond ε_q = 0.3 for η ≤ 0.4, still dilating above"),
    ("sin_psi.max", "sin ψ max (largest dilatancy)", "", ""),
    ("eps_p.end", "−ε_p at the end of the run (dilation)", "", ""),
    ("z.initial", "z initial", "up", "l. 677: z increases to a plateau ~5.6"),
    ("z", "z residual", "up", "l. 692: grows from 3 to 5"),
    ("z_points.initial", "z initial, side-side counted as 2 points", "up", "l. 677 (if the paper counts the two points of a side-side contact)"),
    ("z_points", "z residual, side-side counted as 2 points", "up", "l. 692 (same reading)"),
    ("floating_fraction", "floating fraction (residual)", "linear_down", "l. 660: decreases linearly"),
    ("floating_fraction.initial", "floating fraction initial", "", ""),
    ("P_c.peak", "P(c) peak c (residual)", "up", "l. 707: peak slides from c = 3 to c = 5"),
    ("P_c.max", "largest c with P(c) ≥ 0.5 %", "up", "l. 700-704: broadens, up to 10 neighbours at η = 0.7"),
    ("a_p.initial", "a_p initial", "small_0.4", "l. 622: isotropic (a_p ≈ 0) for η ≤ 0.4 initially"),
    ("a_p.at_0.10", "a_p at ε_q = 0.10", "", ""),
] + [
    ("a_p.at_" + s, "a_p at ε_q = " + s, "negative", "l. 623-624: negative at nearly all stages of shear") for s in ("0.20", "0.30", "0.40")
] + [
    ("a_p", "a_p residual", "negative", "l. 624-627: negative, nearly independent of η, ~ −0.35"),
    ("a_c", "a_c", "up", "l. 898: increases from 0.3 to 0.7"),
    ("a_c_branch", "a'_c", "rise_fall", "l. 898-899: slight increase, then declines to ≈ 0"),
    ("a_ln", "a_ln", "down", "l. 930-932: ≈ 0 at small η, declines to negative values"),
    ("a_lt", "a_lt", "down", "l. 930-932"),
    ("a_ln_branch", "a_ln'", "down", "l. 930-932"),
    ("a_fn", "a_fn", "up", "l. 946-948: a_fn, a_fn' grow slowly until 0.4, then a_fn ~ constant"),
    ("a_ft", "a_ft", "up", "l. 950-955: a_ft increases with η"),
    ("a_fn_branch", "a_fn'", "up", "l. 946-948: a_fn' increases"),
    ("a_ft_branch", "a_ft'", "up", "l. 949-950: a_ft' grows much faster with η"),
    ("q_over_p", "q/p (snapshots)", "", ""),
    ("half_sum", "½(a_c+a_ln+a_lt+a_fn+a_ft)", "equals_qp", "l. 1042-1046: ≈ q/p (eq. q_p_aniso2)"),
    ("half_sum_branch", "½(a'_c+a_ln'+a_fn'+a_ft')", "equals_qp", "l. 1042-1046: ≈ q/p, more accurate"),
    ("k_cc", "k_cc", "down", "l. 1241: declines from 1 to 0.2"),
    ("k_cs", "k_cs", "up", "l. 1243: increases from 0 to 0.6"),
    ("k_ss", "k_ss", "up", "l. 1243: increases from 0 to 0.2"),
    ("q_cc_over_p", "q_cc/p", "down", "l. 1274-1278: q_cc/p opposite to q_cs/p; cc dominates below 0.3"),
    ("q_cs_over_p", "q_cs/p", "up", "l. 1274-1278: cs dominates above 0.3"),
    ("q_ss_over_p", "q_ss/p", "small_0.4", "l. 1279: ≈ 0 for η < 0.4"),
    ("fn.alpha", "f_n' pdf α (exp. fall-off, f > ⟨f⟩)", "down", "l. 1151-1153: both decrease"),
    ("fn.beta", "f_n' pdf β (power law, f < ⟨f⟩)", "down", "l. 1151-1153"),
    ("ft.alpha", "f_t' pdf α", "down", "l. 1170-1172: both decrease"),
    ("ft.beta", "f_t' pdf β", "down", "l. 1170-1172"),
    ("weak_fraction", "weak-force proportion", "up", "l. 1199: grows from 60 % to 70 %"),
    ("sliding_fraction", "sliding fraction", "up", "l. 1095: grows with η"),
]
# The connectivity under the four definitions of experiments/granular/analysis.hpp (ConnectivityDefinitions).
DEFINITIONS = [("paper", "the paper's: one pass, f_n > 0 (the headline z, P(c), floating fraction)"),
               ("paper_threshold", "one pass, f_n > 1 % of the mean f_n"),
               ("cascade", "cascade removal (the 2-core), f_n > 0: nscd's earlier headline"),
               ("cascade_threshold", "cascade removal, f_n > 1 % of the mean f_n")]
QS_WALLS = ("left", "bottom", "right", "top")
EXTRA = ["z.%s" % d for d, _ in DEFINITIONS] + ["floating_fraction.%s" % d for d, _ in DEFINITIONS] + \
        ["z.%s.initial" % d for d, _ in DEFINITIONS] + ["floating_fraction.%s.initial" % d for d, _ in DEFINITIONS] + [
         "max_penetration.max", "z_cc", "z_cs", "z_ss", "a_c_cc", "a_c_cs", "a_c_ss", "inertia_number", "solver_iterations",
         "solver_error", "residual.eps_q_begin", "residual.eps_q_end", "particles"] + ["P_c.%d" % c for c in range(2, 13)]
NO_DISKS = {"a_p", "a_p.initial", "a_p.at_0.10", "a_p.at_0.20", "a_p.at_0.30", "a_p.at_0.40"}   # disks have no orientation: left out at eta = 0

RULES = """\
Trend rules (applied to the seed-mean of each quantity as a sequence over the η values
present; fewer than 3 η values with data: "n/a"):

* **up** / **down**: Spearman rank correlation ρ between η and the value ≥ +0.8 (up) or
  ≤ −0.8 (down). ρ is printed; ρ = ±1 means strictly monotone. With 3 η values only a
  strictly monotone sequence passes; with 8 a few neighbour swaps are tolerated.
* **linear up** / **linear down**: as up / down, and the least-squares line in η has R² ≥ 0.8.
* **max near 0.4**: the η of the largest value lies in [0.3, 0.5] and that value exceeds the
  values at both the smallest and the largest η (needs an η in [0.3, 0.5] and η on both sides).
* **rise then fall** (a'_c): the largest value is at neither end of the η range, and the value
  at the largest η is below the value at the smallest η.
* **negative** (a_p residual): every value < 0. a_p is left out at η = 0 (disks have no
  orientation; the summary's 0 there is a convention, not a measurement).
* **≈ 0 below 0.4**: |value| ≤ 0.05 (q_ss/p) or ≤ 0.1 (a_p initial) at every η < 0.4 (≤ 0.4 for a_p).
* **≈ q/p** (half sums): |½Σa − q/p| ≤ 0.1 · q/p at every η (q/p from the same snapshots).
* **plateau** (ε_p): residual sin ψ = −dε_p/dε_q over the residual window; plateau means
  |sin ψ| < 0.05. Matches if every η ≤ 0.4 is on a plateau and every η > 0.4 is not; "n/a"
  when the runs end before ε_q = 0.3 (the paper's plateau starts there).
* **crossing** (k_cs = k_cc, q_cs/p = q_cc/p): the η where the difference of the seed-means
  changes sign, by linear interpolation between neighbouring η; matches if within ±0.1 of
  the paper's η.
"""

TREND_TEXT = {"up": "monotone up", "down": "monotone down", "linear_up": "linear up",
              "linear_down": "linear down", "max_0.4": "max near η = 0.4", "rise_fall": "rise then fall",
              "negative": "negative", "small_0.4": "≈ 0 below η = 0.4", "equals_qp": "≈ q/p",
              "plateau": "plateau for η ≤ 0.4", "": ""}

_warnings = []
_sweep_folder = None  # paths in the report's notes are relative to it


def warn(message):
    if _sweep_folder:
        message = message.replace(_sweep_folder.rstrip(os.sep) + os.sep, "")
    _warnings.append(message)
    npl.warn(message)


def fnum(v):
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v)) else float("nan")


# ------------------------------------------------------------------------------ reading
def find_runs(sweep):
    global _sweep_folder
    _sweep_folder = sweep
    runs = []
    for name in sorted(os.listdir(sweep)):
        m = RUN_RE.match(name)
        path = os.path.join(sweep, name)
        if not m or not os.path.isdir(path):
            continue
        eta, seed = float(m.group(1)), int(m.group(2))
        run = dict(name=name, path=path, eta=round(eta, 6), seed=seed, summary=None, series=None)
        try:
            run["summary"] = npl.read_summary(path)
        except (OSError, UnicodeDecodeError) as e:
            warn("%s: summary.toml unreadable (%s); run skipped for the table" % (path, e))
        if run["summary"] is None:
            warn("%s/summary.toml: missing; run skipped for the table" % path)
        else:
            se = fnum(run["summary"].get("eta"))
            if math.isfinite(se) and abs(se - eta) > 1e-9:
                warn("%s: summary.toml says eta = %g, the folder name %g; using the folder name" % (path, se, eta))
        try:
            run["series"] = npl.read_series(os.path.join(path, "series.csv"))
        except npl.InputError as e:
            warn("%s; run skipped for the curves" % e)
        if run["summary"] is None and run["series"] is None:
            continue
        meta = npl.read_metadata(os.path.join(path, "snapshots", "compacted.h5"))
        run["compaction_converged"] = meta.get("compaction_converged")
        runs.append(run)
    return runs


def run_value(run, qid):
    """A run's residual mean of quantity qid (NaN when absent)."""
    s = run["summary"]
    if qid == "eps_p.end":
        se = run["series"]
        return float(-se["eps_p"][-1]) if se is not None and "eps_p" in se else float("nan")
    if s is None:
        return float("nan")
    if qid in ("P_c.peak", "P_c.max"):
        pc = pc_of(s)
        if pc is None:
            return float("nan")
        if qid == "P_c.peak":
            return float(np.argmax(pc))
        big = np.where(pc >= 0.005)[0]
        return float(big.max()) if len(big) else float("nan")
    for k in (qid + ".mean", qid):
        if k in s:
            return fnum(s[k])
    return float("nan")


def run_std(run, qid):
    s = run["summary"]
    return fnum(s.get(qid + ".std")) if s else float("nan")


def pc_of(summary, suffix=""):
    values = {}
    for k, v in summary.items():
        m = re.fullmatch(r"P_c\.(\d+)(\.mean)?" if not suffix else r"P_c\.(\d+)\." + suffix, k)
        if m:
            values[int(m.group(1))] = fnum(v)
    if not values:
        return None
    pc = np.zeros(max(values) + 1)
    for c, v in values.items():
        pc[c] = v if math.isfinite(v) else 0.0
    return pc


# ---------------------------------------------------------------------------- aggregate
def aggregate(runs):
    """{eta: {qid: (mean, std over seeds, mean residual std, n, [per-run values])}}."""
    etas = sorted({r["eta"] for r in runs})
    table = {}
    for eta in etas:
        group = [r for r in runs if r["eta"] == eta]
        row = {"_runs": group}
        missing = {}
        for qid in [q[0] for q in Q] + EXTRA:
            if qid in NO_DISKS and eta == 0:
                row[qid] = (float("nan"), float("nan"), float("nan"), 0, [])
                continue
            vals = [(r["seed"], run_value(r, qid), run_std(r, qid)) for r in group]
            good = [(s, v, sd) for s, v, sd in vals if math.isfinite(v)]
            for s, v, sd in vals:
                if not math.isfinite(v) and (r_has_summary(group, s) or qid == "eps_p.end") and qid != "P_c.max":
                    missing.setdefault(s, []).append(qid)
            if not good:
                row[qid] = (float("nan"), float("nan"), float("nan"), 0, [])
                continue
            v = np.array([g[1] for g in good])
            sds = np.array([g[2] for g in good])
            rstd = float(np.nanmean(sds)) if np.isfinite(sds).any() else float("nan")
            row[qid] = (float(v.mean()), float(v.std()), rstd, len(v), list(v))
        for s, keys in sorted(missing.items()):
            warn("eta %.2f seed %d: no value for %s; those points skipped" % (eta, s, ", ".join(keys)))
        table[eta] = row
    return etas, table


def r_has_summary(group, seed):
    return any(r["seed"] == seed and r["summary"] is not None for r in group)


# -------------------------------------------------------------------------------- trends
def judge(trend, etas, means, qp=None, max_eps_q=float("nan")):
    """(verdict, statistic) for one quantity: verdict 'yes', 'no' or 'n/a (...)'."""
    e = np.array([x for x, m in zip(etas, means) if math.isfinite(m)])
    v = np.array([m for m in means if math.isfinite(m)])
    if not trend:
        return "", ""
    if trend not in ("small_0.4", "negative", "equals_qp", "plateau") and len(e) < 3:
        return "n/a (%d η with data)" % len(e), ""
    if len(e) == 0:
        return "n/a (no data)", ""
    if trend in ("up", "down", "linear_up", "linear_down"):
        rho = npl.spearman(e, v)
        if not math.isfinite(rho):
            return "no", "ρ undefined (constant)"
        ok = rho >= 0.8 if trend.endswith("up") else rho <= -0.8
        stat = "ρ = %+.2f" % rho
        if trend.startswith("linear"):
            _, _, r2 = npl.linear_fit(e, v)
            ok = ok and math.isfinite(r2) and r2 >= 0.8
            stat += ", R²(η) = %.2f" % r2
        return ("yes" if ok else "no"), stat
    if trend == "max_0.4":
        k = int(np.argmax(v))
        if not ((e >= 0.3 - 1e-9) & (e <= 0.5 + 1e-9)).any() or e.min() >= 0.3 or e.max() <= 0.5 - 1e-9:
            return "n/a (needs η in [0.3, 0.5] and on both sides)", "argmax η = %.2f" % e[k]
        ok = 0.3 - 1e-9 <= e[k] <= 0.5 + 1e-9 and v[k] > v[0] and v[k] > v[-1]
        return ("yes" if ok else "no"), "argmax η = %.2f" % e[k]
    if trend == "rise_fall":
        k = int(np.argmax(v))
        ok = 0 < k < len(v) - 1 and v[-1] < v[0]
        return ("yes" if ok else "no"), "argmax η = %.2f, last − first = %+.3f" % (e[k], v[-1] - v[0])
    if trend == "negative":
        return ("yes" if (v < 0).all() else "no"), "max = %+.3f" % v.max()
    if trend == "small_0.4":
        tol, lim = (0.1, 0.4 + 1e-9) if trend == "small_0.4" and qp == "a_p" else (0.05, 0.4 - 1e-9)
        sel = e <= lim
        if not sel.any():
            return "n/a (no η < 0.4)", ""
        worst = float(np.abs(v[sel]).max())
        return ("yes" if worst <= tol else "no"), "max abs = %.3f (tol %.2f)" % (worst, tol)
    if trend == "equals_qp":
        if qp is None:
            return "n/a (no q/p)", ""
        qpv = np.array([q for q, m in zip(qp, means) if math.isfinite(m)])
        rel = np.abs(v - qpv) / np.abs(qpv)
        rel = rel[np.isfinite(rel)]
        if not len(rel):
            return "n/a (no q/p)", ""
        return ("yes" if rel.max() <= 0.1 else "no"), "max abs diff / (q/p) = %.1f %%" % (100 * rel.max())
    if trend == "plateau":
        if not math.isfinite(max_eps_q) or max_eps_q < 0.3:
            return "n/a (runs end at ε_q = %.2f < 0.3)" % max_eps_q, ""
        low, high = np.abs(v[e <= 0.4 + 1e-9]), v[e > 0.4 + 1e-9]
        ok = (low < 0.05).all() and (high >= 0.05).all()
        return ("yes" if ok else "no"), "max abs sin ψ at η ≤ 0.4: %s" % (("%.3f" % low.max()) if len(low) else "-")
    return "", ""


def crossing(etas, a, b):
    """The eta where a - b changes sign (linear interpolation), or NaN."""
    d = [(e, x - y) for e, x, y in zip(etas, a, b) if math.isfinite(x) and math.isfinite(y)]
    for (e0, d0), (e1, d1) in zip(d, d[1:]):
        if d0 == 0:
            return e0
        if d0 * d1 < 0:
            return e0 + (e1 - e0) * d0 / (d0 - d1)
    if d and d[-1][1] == 0:
        return d[-1][0]
    return float("nan")


# ------------------------------------------------------------------------------ writing
def fmt(v, std=None, digits=3):
    if not math.isfinite(v):
        return "–"
    s = ("%." + str(digits) + "f") % v
    if std is not None and math.isfinite(std) and std > 0:
        s += " ± " + ("%." + str(digits) + "f") % std
    return s


def write_csv(path, etas, table):
    cols = ["eta", "alpha", "runs", "seeds"]
    ids = [q[0] for q in Q] + EXTRA
    for qid in ids:
        cols += [qid + "_mean", qid + "_std", qid + "_rstd"]
    lines = [",".join(cols)]
    for eta in etas:
        row = table[eta]
        seeds = " ".join(str(r["seed"]) for r in row["_runs"])
        out = ["%.4g" % eta, "%.6g" % (1 / (1 - eta)), str(len(row["_runs"])), seeds]
        for qid in ids:
            m, s, rs, n, _ = row[qid]
            out += ["%.8g" % x if math.isfinite(x) else "" for x in (m, s, rs)]
        lines.append(",".join(out))
    return write_text(path, "\n".join(lines) + "\n")


def caveat_text(runs, max_eps_q):
    """What the reader must keep in mind, from what was actually run."""
    particles = [int(fnum(r["summary"].get("particles"))) for r in runs
                 if r["summary"] and math.isfinite(fnum(r["summary"].get("particles")))]
    n = min(particles) if particles else 0
    text = ("**Packing size**: %d particles per run against the paper's 13000, so values fluctuate "
            "more than in the paper; read the trends with the spread in mind." % n)
    if not (max_eps_q >= 0.3):
        text += (" These runs end at ε_q = %.2f, before the paper's residual state (beyond ε_q = 0.3): "
                 "the \"residual\" averages are early-shear values." % max_eps_q)
    return text


def sizes_text(runs, etas, table):
    parts = []
    particles = sorted({int(fnum(r["summary"].get("particles"))) for r in runs
                        if r["summary"] and math.isfinite(fnum(r["summary"].get("particles")))})
    ends = [float(np.nanmax(r["series"]["eps_q"])) for r in runs if r["series"] is not None]
    rb = [fnum(r["summary"].get("residual.eps_q_begin")) for r in runs if r["summary"]]
    re_ = [fnum(r["summary"].get("residual.eps_q_end")) for r in runs if r["summary"]]
    snaps = [fnum(r["summary"].get("residual.snapshots")) for r in runs if r["summary"]]
    parts.append("* runs: %d (%s)" % (len(runs), ", ".join("η = %.2f: %d seed(s)" % (e, len(table[e]["_runs"]))
                                                          for e in etas)))
    parts.append("* particles per run: %s (the paper used 13000 particles per packing)"
                 % (", ".join(map(str, particles)) if particles else "unknown (no summary.toml)"))
    if ends:
        parts.append("* shear strain reached: ε_q = %.3f to %.3f (the paper sheared to ε_q ≈ 0.4 and beyond; its "
                     "residual state and ε_p plateau lie beyond ε_q = 0.3)" % (min(ends), max(ends)))
    rb, re_ = [x for x in rb if math.isfinite(x)], [x for x in re_ if math.isfinite(x)]
    if rb and re_:
        parts.append("* residual window (summary.toml, last half of the range after the q/p peak): ε_q from "
                     "%.3f–%.3f to %.3f–%.3f, %s snapshot(s) per run" % (min(rb), max(rb), min(re_), max(re_),
                     "/".join(sorted({"%d" % s for s in snaps if math.isfinite(s)})) or "?"))
    parts.append("* mean ± std: mean and population std over the seeds of each run's residual-state mean "
                 "(std 0 and not shown with one seed); plots' error bars are the residual-state std "
                 "(the paper's error bars), averaged over seeds")
    return "\n".join(parts), (max(ends) if ends else float("nan"))


def run_costs(sweep):
    """Every run folder of the sweep, finished or not: how far it got and what it cost, from
    parameters.toml, series.csv and the checkpoint's step history (history/seconds, the
    solver's status per step; metadata shear_start_step)."""
    rows = []
    for name in sorted(os.listdir(sweep)):
        path = os.path.join(sweep, name)
        if not RUN_RE.match(name) or not os.path.isdir(path):
            continue
        row = dict(name=name, state="not started", eps_q=float("nan"), eps_q_max=float("nan"), particles=0,
                   steps=0, shear_steps=0, seconds=float("nan"), unconverged=0)
        parameters = npl.read_flat_toml(os.path.join(path, "parameters.toml")) or {}
        if math.isfinite(fnum(parameters.get("particles"))):
            row["particles"] = int(parameters["particles"])
        row["eps_q_max"] = fnum(parameters.get("eps_q_max"))
        try:
            series = npl.read_series(os.path.join(path, "series.csv"))
            row["eps_q"] = float(np.nanmax(series["eps_q"]))
        except (npl.InputError, KeyError, ValueError):
            pass
        checkpoint = os.path.join(path, "checkpoint.h5")
        if os.path.exists(checkpoint):
            import h5py
            try:
                with h5py.File(checkpoint, "r") as f:
                    seconds = np.asarray(f["history/seconds"], dtype=float)
                    status = np.asarray(f["history/status"])
                    meta = dict(zip(npl._strings(f["metadata/keys"]), npl._strings(f["metadata/values"])))
                try:  # the stage "compaction" has no shear step yet
                    start = len(seconds) if meta.get("stage") == "compaction" else int(float(meta["shear_start_step"]))
                except (KeyError, ValueError):
                    start = len(seconds)
                row.update(steps=len(seconds), shear_steps=max(0, len(seconds) - start),
                           seconds=float(seconds.sum()), unconverged=int(np.count_nonzero(status != 0)))
            except (OSError, KeyError) as e:
                warn("%s: unreadable (%s); its cost is not shown" % (checkpoint, e))
        if parameters:
            row["state"] = "started, no checkpoint yet"
        if os.path.exists(os.path.join(path, "summary.toml")):
            row["state"] = "finished"
        elif row["steps"] > 0:
            row["state"] = "shearing" if row["shear_steps"] > 0 else "compacting"
        rows.append(row)
    return rows


def write_runs_md(path, rows):
    """runs.md: the table of costs_md (kept out of comparison.md, which a resumed sweep
    reproduces to the byte, while the seconds differ from one machine and run to the next)."""
    text = "\n".join(["# The runs of this sweep", "", "Generated by `scripts/sweep_report.py`.", ""] + costs_md(rows))
    write_text(path, text)
    return path


def costs_md(rows):
    lines = ["## How far each run got and what it cost", "",
             "From each run folder, finished or not (`checkpoint.h5`: the solver's seconds and status of every "
             "step since the start, up to the last checkpoint): the strain reached, the steps (compaction and "
             "shear), the time spent in steps, that time per particle and per step, and the steps that ended "
             "above the solver's tolerance.", "",
             "| run | state | ε_q reached | steps (shear) | step time | s per particle-step | unconverged steps |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        reached = ("%.3f of %.2f" % (r["eps_q"], r["eps_q_max"])) if math.isfinite(r["eps_q"]) else "–"
        per = (r["seconds"] / (r["steps"] * r["particles"])) if r["steps"] and r["particles"] else float("nan")
        lines.append("| %s | %s | %s | %s | %s | %s | %s |" % (
            r["name"], r["state"], reached, ("%d (%d)" % (r["steps"], r["shear_steps"])) if r["steps"] else "–",
            ("%.0f s" % r["seconds"]) if math.isfinite(r["seconds"]) else "–",
            ("%.2e" % per) if math.isfinite(per) else "–", r["unconverged"] if r["steps"] else "–"))
    return lines + [""]


def read_verdicts(md_path):
    """The trend verdicts of an earlier report: {quantity: (ours, verdict)}, read from the
    table under its "## Comparison" heading (the last two columns)."""
    verdicts, inside = {}, False
    with open(md_path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("## "):
                inside = line.strip() == "## Comparison"
                continue
            if not inside or not line.startswith("|") or line.startswith("|---"):
                continue
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if len(cells) < 3 or cells[0] == "quantity":
                continue
            if cells[-1].strip("*"):
                verdicts[cells[0].replace("\\|", "|")] = (cells[-2].replace("\\|", "|"), cells[-1].strip("*"))
    return verdicts


def changed_verdicts_md(now, previous, previous_name):
    """The quantities whose verdict differs from an earlier sweep's, with both statistics."""
    lines = ["## Verdicts that changed against %s" % previous_name, "",
             "The quantities whose trend verdict differs from the earlier report's, with the statistic each "
             "verdict rests on (the column \"ours\" of both tables).", ""]
    rows = [(q, previous[q], now[q]) for q in now if q in previous and previous[q][1] != now[q][1]]
    if rows:
        lines += ["| quantity | before: ours | before | now: ours | now |", "|---|---|---|---|---|"]
        for q, (s0, v0), (s1, v1) in rows:
            lines.append("| %s | %s | %s | %s | **%s** |" % tuple(c.replace("|", "\\|") for c in (q, s0, v0, s1, v1)))
    else:
        lines.append("No verdict changed.")
    only_now = [q for q in now if q not in previous]
    only_before = [q for q in previous if q not in now]
    if only_now:
        lines += ["", "Judged here only: %s." % "; ".join(only_now)]
    if only_before:
        lines += ["", "Judged in the earlier report only: %s." % "; ".join(only_before)]
    same = sum(1 for q in now if q in previous and previous[q][1] == now[q][1])
    lines += ["", "%d verdict(s) changed, %d unchanged." % (len(rows), same), ""]
    return lines


def write_md(path, runs, etas, table, fits, crossings, previous=None, previous_name=""):
    sizes, max_eps_q = sizes_text(runs, etas, table)
    verdicts = {}
    qp = [table[e]["q_over_p"][0] for e in etas]
    lines = ["# Elongation sweep against Azema & Radjai (2010)", "",
             "Generated by `scripts/sweep_report.py` from the run folders of this sweep. "
             "Paper values: %s, as quoted with their sentences in the script's PAPER dict; the "
             "table of what the paper states: `docs/biaxial.md`." % PAPER_REF, "",
             "## What was run", "", sizes, "",
             caveat_text(runs, max_eps_q), "",
             "How far each run got and what it cost: [runs.md](runs.md).", ""]
    head = ["quantity"] + ["η = %.2f" % e for e in etas] + ["paper η = 0", "paper η = 0.7",
                                                             "paper's trend", "ours", "matches"]
    lines += ["## Comparison", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    counts = {"yes": 0, "no": 0, "n/a": 0}
    for qid, label, trend, src in Q:
        means = [table[e][qid][0] for e in etas]
        stds = [table[e][qid][1] for e in etas]
        digits = 0 if qid.startswith("P_c.") else 3
        pv = PAPER.get(qid, ({}, ""))[0]
        p0 = ("%g" % pv[0.0]) if 0.0 in pv else ""
        p7 = ("%g" % pv[0.7]) if 0.7 in pv else ""

        verdict, stat = judge(trend, etas, means, qp=qp if trend == "equals_qp" else ("a_p" if qid == "a_p.initial" else None),
                              max_eps_q=max_eps_q)
        if verdict:
            counts["yes" if verdict == "yes" else "no" if verdict == "no" else "n/a"] += 1
        trend_text = TREND_TEXT[trend]
        if qid == "solid_fraction.initial":
            trend_text += " (paper: 0.90 at η = 0.4)"
        cells = [label] + [fmt(m, s, digits) for m, s in zip(means, stds)] + [p0, p7, trend_text, stat,
                                                                             "**%s**" % verdict if verdict else ""]
        if verdict:
            verdicts[label] = (stat, verdict)
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    for cid, label, src_key in (("k_cs_k_cc", "η where k_cs = k_cc", "cross.k_cs_k_cc"),
                                ("q_cs_q_cc", "η where q_cs/p = q_cc/p", "cross.q_cs_q_cc")):
        x = crossings[cid]
        target = PAPER[src_key][0]["eta"]
        if len(etas) < 3:
            verdict, stat = "n/a (%d η)" % len(etas), ("η = %.2f" % x) if math.isfinite(x) else ""
        elif math.isfinite(x):
            verdict = "yes" if abs(x - target) <= 0.1 + 1e-9 else "no"
            stat = "η = %.2f" % x
        else:
            verdict, stat = ("n/a (no sign change)" if len(etas) >= 2 else "n/a"), ""
        counts["yes" if verdict == "yes" else "no" if verdict == "no" else "n/a"] += 1
        cells = [label] + [""] * len(etas) + ["", "", "crossing near η = %.1f" % target, stat, "**%s**" % verdict]
        verdicts[label] = (stat, verdict)
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines += ["", "Trend verdicts: %d yes, %d no, %d not testable." % (counts["yes"], counts["no"], counts["n/a"]), ""]
    if previous is not None:
        lines += changed_verdicts_md(verdicts, previous, previous_name)

    lines += quasi_static_md(runs)
    lines += definitions_md(etas, table)
    lines += ["## sin φ* against η and against α = 1/(1 − η)", ""]
    for name, (a, b, r2) in fits.items():
        lines.append("* %s: sin φ* = %s + %s · %s, R² = %s" % (name, fmt(a, digits=4), fmt(b, digits=4),
                                                            "η" if name.startswith("η") else "α", fmt(r2, digits=4)))
    n_sp = sum(1 for e in etas if math.isfinite(table[e]["sin_phi"][0]))
    if n_sp < 3:
        lines.append("* only %d η value(s) with sin φ*: a line through 2 points has R² = 1, so this says nothing yet"
                     % n_sp)
    elif all(math.isfinite(f[2]) for f in fits.values()):
        better = "η" if fits["η"][2] >= fits["α"][2] else "α"
        good = fits[better][2] >= 0.8
        lines.append("* the line fits better in %s (%s)%s; the paper finds sin φ* linear in η, not in α (l. 443-449)"
                     % (better, "as in the paper" if better == "η" else "unlike the paper",
                        "" if good else ", but neither fit is good (R² < 0.8): sin φ* is not linear in either here"))
    lines += ["", "Least squares over the seed-means of sin φ* (one point per η).", "", "## Rules", "", RULES,
              "## Paper values used (source lines)", ""]
    for k, (vals, src) in PAPER.items():
        shown = ", ".join(("η = %g: %g" % (e, v)) if isinstance(e, float) else ("%s = %g" % (e, v))
                          for e, v in vals.items())
        lines.append("* `%s`: %s — %s" % (k, shown, src))
    lines += ["", "## Sanity checks", ""]
    bad = []
    for e in etas:
        for key in ("solid_fraction.initial", "solid_fraction"):
            m = table[e][key][0]
            if math.isfinite(m) and m > 1.0:
                bad.append("* η = %.2f: %s = %.3f > 1: the particles overlap (max_penetration.max = %s r_min); "
                           "geometric quantities at this η are not physical"
                           % (e, key, m, fmt(table[e]["max_penetration.max"][0], digits=2)))
                break
        pen = table[e]["max_penetration.max"][0]
        if math.isfinite(pen) and pen > 0.1 and not (bad and bad[-1].startswith("* η = %.2f" % e)):
            bad.append("* η = %.2f: max_penetration.max = %.2f r_min (more than 0.1 r_min)" % (e, pen))
    for r in runs:
        if r.get("compaction_converged") == "0":
            bad.append("* %s: the isotropic compaction stopped at its step limit before equilibrium "
                       "(snapshots/compacted.h5 metadata compaction_converged = 0)" % r["name"])
    lines += bad if bad else ["* solid fractions ≤ 1, penetrations ≤ 0.1 r_min and converged compactions in every run"]
    lines += ["", "## Data missing or skipped", ""]
    if _warnings:
        uniq = list(dict.fromkeys(_warnings))
        lines += ["* " + w for w in uniq]
    else:
        lines.append("* none")
    lines.append("")
    return write_text(path, "\n".join(lines))


QS_TEXT = """\
Per run, over the residual window of series.csv (`experiments/granular/quasi_static.hpp`): each wall's
load over its nominal load (left and right: σ0 times the height; bottom and top: their mean),
mean ± std; the Love-Weber σ_xx over σ0 and over the walls' σ_xx; E_kin/(p V); the solver steps
whose status is not converged (over the shear, and in the residual window) with their largest
error. **Passed** when every wall's mean ratio is within 5 % of 1, every wall's std is within
0.10, and the mean Love-Weber σ_xx is within 2 % of σ0. The last two columns judge the same
criteria on the walls' loads averaged over each series interval (what a load cell reads:
`left_load_ratio_interval`, ... in series.csv), the left wall's shown.
"""


def quasi_static_md(runs):
    """The per-run quasi-static check, from each summary.toml."""
    lines = ["## Quasi-static check of the residual state", "", QS_TEXT]
    head = ["run"] + ["%s wall" % w for w in QS_WALLS] + ["σ_xx/σ0", "σ_xx/σ_xx(walls)", "E_kin/(pV)",
                                                          "unconverged steps (shear / residual)", "worst error",
                                                          "passed", "left wall, interval mean",
                                                          "passed, interval means"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    passed = checked = 0
    for r in sorted(runs, key=lambda r: (r["eta"], r["seed"])):
        s = r["summary"] or {}
        if "quasi_static.passed" not in s:
            lines.append("| " + " | ".join([r["name"]] + ["–"] * (len(head) - 2) + ["no check (summary without it)"]) + " |")
            continue
        checked += 1
        ok = fnum(s.get("quasi_static.passed")) == 1
        passed += ok
        why = []
        if fnum(s.get("quasi_static.walls_mean_ok")) != 1:
            why.append("wall mean")
        if fnum(s.get("quasi_static.walls_std_ok")) != 1:
            why.append("wall std")
        if fnum(s.get("quasi_static.sigma_xx_ok")) != 1:
            why.append("σ_xx")
        cells = [r["name"]]
        cells += [fmt(fnum(s.get("%s_load_ratio.mean" % w)), fnum(s.get("%s_load_ratio.std" % w)), 2) for w in QS_WALLS]
        cells += [fmt(fnum(s.get("sigma_xx_over_sigma0.mean")), fnum(s.get("sigma_xx_over_sigma0.std")), 3),
                  fmt(fnum(s.get("sigma_xx_over_wall.mean")), fnum(s.get("sigma_xx_over_wall.std")), 3),
                  "%.1e" % fnum(s.get("kinetic_over_pV.mean")),
                  "%d / %d" % (fnum(s.get("unconverged_steps.total")), fnum(s.get("unconverged_steps.residual")))
                  if math.isfinite(fnum(s.get("unconverged_steps.total"))) else "–",
                  "%.1e" % fnum(s.get("unconverged_error.max")),
                  "**yes**" if ok else "**no** (%s)" % ", ".join(why)]
        if "quasi_static_interval.passed" in s:
            cells += [fmt(fnum(s.get("left_load_ratio_interval.mean")), fnum(s.get("left_load_ratio_interval.std")), 2),
                      "**yes**" if fnum(s.get("quasi_static_interval.passed")) == 1 else "**no**"]
        else:
            cells += ["–", "–"]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines += ["", "Quasi-static check: %d of %d checked runs pass%s." %
              (passed, checked, "" if checked == len(runs) else " (%d runs have no check)" % (len(runs) - checked)), ""]
    return lines


def definitions_md(etas, table):
    """z and the floating fraction under each connectivity definition, against the paper."""
    lines = ["## Connectivity under each definition", "",
             "Each side-side contact counts once in every definition; a particle with fewer than two "
             "force-bearing contacts floats. `one pass`: that is all (the paper, section IV.B); `cascade`: a "
             "floating particle's contacts then leave its neighbours' counts, repeatedly. The headline rows "
             "above use the paper's definition. Residual means over the residual snapshots (± std over seeds).", ""]
    head = ["definition", "quantity"] + ["η = %.2f" % e for e in etas] + ["paper η = 0", "paper η = 0.7"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for qty, paper_key in (("z", "z"), ("floating_fraction", "floating_fraction"), ("z.%s.initial", "z.initial")):
        for d, text in DEFINITIONS:
            qid = (qty % d) if "%s" in qty else "%s.%s" % (qty, d)
            pv = PAPER.get(paper_key, ({}, ""))[0]
            cells = [text, {"z": "z residual", "floating_fraction": "floating fraction"}.get(qty, "z initial")]
            cells += [fmt(table[e][qid][0], table[e][qid][1]) for e in etas]
            cells += [("%g" % pv[0.0]) if 0.0 in pv else "", ("%g" % pv[0.7]) if 0.7 in pv else ""]
            lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return lines


# -------------------------------------------------------------------------------- plots
def _errorbar(ax, etas, table, qid, x=None, **kw):
    """Seed-means with residual-std error bars, the individual seeds as small dots."""
    xs, ms, es = [], [], []
    for e in etas:
        m, s, rs, n, vals = table[e][qid]
        if not math.isfinite(m):
            continue
        xv = e if x is None else x(e)
        xs.append(xv)
        ms.append(m)
        es.append(rs if math.isfinite(rs) else 0.0)
        if n > 1:
            ax.plot([xv] * n, vals, ls="none", marker=".", ms=3, color=kw.get("color", "black"), alpha=0.4)
    if not xs:
        return False
    ax.errorbar(xs, ms, yerr=es, capsize=3, marker=kw.pop("marker", "o"), **kw)
    return True


def _paper_points(ax, qid, label=True, x=None, **kw):
    vals = PAPER.get(qid, ({}, ""))[0]
    pts = [(e, v) for e, v in vals.items() if isinstance(e, float)]
    if not pts:
        return
    style = dict(PAPER_STYLE)
    style.update(kw)
    ax.plot([p[0] if x is None else x(p[0]) for p in pts], [p[1] for p in pts], **style)
    if label:
        ax.plot([], [], label="paper (stated; colour = its quantity)", **PAPER_STYLE)


def _curves(ax, etas, table, column, transform=lambda v: v):
    for e in etas:
        runs = [r for r in table[e]["_runs"] if r["series"] is not None and column in r["series"]]
        if not runs:
            warn("eta %.2f: no series.csv with %s; no curve" % (e, column))
            continue
        if len(runs) == 1:
            x, y = runs[0]["series"]["eps_q"], transform(runs[0]["series"][column])
        else:
            top = min(float(np.nanmax(r["series"]["eps_q"])) for r in runs)
            x = np.linspace(0, top, 300)
            y = np.mean([np.interp(x, r["series"]["eps_q"], transform(r["series"][column]), left=np.nan)
                         for r in runs], axis=0)
        ax.plot(x, y, color=eta_color(e), label=r"$\eta$ = %.2f%s" % (e, " (%d seeds)" % len(runs) if len(runs) > 1 else ""))


def _finish(ax, xlabel=r"elongation $\eta$", ylabel=None, title=None, legend=True, loc="best"):
    ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(loc=loc)


def make_plots(sweep, runs, etas, table, fits, network_etas, size_note):
    out = os.path.join(sweep, "plots")
    os.makedirs(out, exist_ok=True)
    written = []
    EQ = r"shear strain $\varepsilon_q$"

    def save(fig, name):
        written.append(write_png(fig, os.path.join(out, name)))

    def job(name, fn):
        try:
            fn(name)
        except Exception as e:  # one bad plot must not cost the others
            warn("plots/%s: %s: %s" % (name, type(e).__name__, e))
            plt.close("all")

    def p_qp(name):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        _curves(ax, etas, table, "q_over_p")
        _finish(ax, EQ, "normalised shear stress q/p  [-]", "q/p against shear strain (%s)" % size_note)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        save(fig, name)

    def p_ep(name):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        _curves(ax, etas, table, "eps_p", transform=lambda v: -v)
        ax.axhline(0, color="0.5", lw=0.8)
        _finish(ax, EQ, r"volumetric strain $-\varepsilon_p$  (dilation > 0)",
                "cumulative volumetric strain (%s)" % size_note, loc="upper left")
        ax.set_xlim(left=0)
        save(fig, name)

    def p_sinphi(name):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.0), sharey=True)
        alpha_of = lambda e: 1.0 / (1.0 - e)  # noqa: E731
        for ax, key, x, xl in ((a1, "α", alpha_of, r"aspect ratio $\alpha = 1/(1-\eta)$"),
                               (a2, "η", None, r"elongation $\eta$")):
            _errorbar(ax, etas, table, "sin_phi", x=x, color="black", ls="none", label=r"$\sin\varphi^*$ (ours)")
            a, b, r2 = fits[key]
            if math.isfinite(b):
                xs = np.linspace(min(etas), max(etas), 50)
                xv = xs if x is None else alpha_of(xs)
                ax.plot(xv, a + b * xv, color="#d62728", ls="--",
                        label="least squares: %.3f %+.3f %s, R² = %s" % (a, b, key, fmt(r2, digits=3)))
            _finish(ax, xl, r"$\sin\varphi^* = (q/p)^*$  [-]", loc="upper left")
        a1.set_title("(a) against aspect ratio")
        a2.set_title("(b) against elongation")
        fig.suptitle("internal friction in the residual state (%s)" % size_note, fontsize=10)
        save(fig, name)

    def p_nu(name):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        keys = [("solid_fraction.initial", "initial")] + [("solid_fraction.at_" + s, r"$\varepsilon_q$ = " + s)
                                                           for s in NU_STRAINS] + [("solid_fraction", "residual")]
        cmap = plt.get_cmap("plasma")
        for k, (key, lab) in enumerate(keys):
            if any(math.isfinite(table[e][key][0]) for e in etas):
                _errorbar(ax, etas, table, key, color=cmap(0.85 * k / max(len(keys) - 1, 1)), label=lab, ms=4)
        _paper_points(ax, "solid_fraction.initial", label=False)
        ax.plot([], [], label=r"paper: $\nu \approx 0.90$ at $\eta$ = 0.4 (initial)", **PAPER_STYLE)
        _finish(ax, ylabel=r"solid fraction $\nu$  [-]", title="solid fraction at several strains (%s)" % size_note)
        save(fig, name)

    def p_z(name):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.0))
        _errorbar(a1, etas, table, "z.initial", color="#1f77b4", label="initial", ls="-")
        _errorbar(a1, etas, table, "z", color="#d62728", label="residual", ls="-")
        _paper_points(a1, "z.initial", mec="#1f77b4")
        _paper_points(a1, "z", label=False, mec="#d62728")
        _errorbar(a1, etas, table, "z_points.initial", color="#1f77b4", label="initial, ss as 2 points", ls="--", marker="s")
        _errorbar(a1, etas, table, "z_points", color="#d62728", label="residual, ss as 2 points", ls="--", marker="s")
        _finish(a1, ylabel="coordination number z  [-]", title="(a) coordination number (floating removed)")
        _errorbar(a2, etas, table, "floating_fraction", color="black", label="residual", ls="-")
        _errorbar(a2, etas, table, "floating_fraction.initial", color="0.55", label="initial", ls=":")
        _paper_points(a2, "floating_fraction")
        _finish(a2, ylabel="fraction of floating particles  [-]", title="(b) floating particles")
        fig.suptitle(size_note, fontsize=10)
        save(fig, name)

    def p_pc(name):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        for e in etas:
            pcs = [pc_of(r["summary"]) for r in table[e]["_runs"] if r["summary"]]
            pcs = [p for p in pcs if p is not None]
            if not pcs:
                warn("eta %.2f: no P_c.* in summary.toml; no P(c) curve" % e)
                continue
            n = max(len(p) for p in pcs)
            mean = np.mean([np.pad(p, (0, n - len(p))) for p in pcs], axis=0)
            c = np.arange(n)
            ax.plot(c[2:], mean[2:], marker="o", color=eta_color(e), label=r"$\eta$ = %.2f" % e)
        ax.set_xticks(range(2, 13))
        _finish(ax, "number of contacts c", "P(c)  [-] (non-floating particles)",
                "connectivity in the residual state (%s)" % size_note)
        save(fig, name)

    def p_aniso(name):
        fig, axes = plt.subplots(2, 2, figsize=(10.5, 8.0))
        (a1, a2), (a3, a4) = axes
        for key, lab, col in (("a_c", r"$a_c$", "black"), ("a_c_branch", r"$a'_c$", "#d62728")):
            _errorbar(a1, etas, table, key, color=col, label=lab, ls="-")
        _paper_points(a1, "a_c")
        _finish(a1, ylabel="anisotropy  [-]", title="(a) contact and branch orientation")
        for key, lab, col in (("a_ln", r"$a_{ln}$", "black"), ("a_lt", r"$a_{lt}$", "#d62728"),
                              ("a_ln_branch", r"$a_{ln'}$", "#2ca02c")):
            _errorbar(a2, etas, table, key, color=col, label=lab, ls="-")
        a2.axhline(0, color="0.5", lw=0.8)
        _finish(a2, ylabel="anisotropy  [-]", title="(b) branch lengths")
        for key, lab, col in (("a_fn", r"$a_{fn}$", "black"), ("a_ft", r"$a_{ft}$", "#d62728"),
                              ("a_fn_branch", r"$a_{fn'}$", "#2ca02c"), ("a_ft_branch", r"$a_{ft'}$", "#1f77b4")):
            _errorbar(a3, etas, table, key, color=col, label=lab, ls="-")
        _finish(a3, ylabel="anisotropy  [-]", title="(c) forces")
        _errorbar(a4, etas, table, "q_over_p", color="black", label=r"$(q/p)^*$ (snapshots)", ls="-")
        _errorbar(a4, etas, table, "half_sum", color="#d62728", ls="--", marker="s",
                  label=r"$\frac{1}{2}(a_c+a_{ln}+a_{lt}+a_{fn}+a_{ft})$")
        _errorbar(a4, etas, table, "half_sum_branch", color="#1f77b4", ls=":", marker="^",
                  label=r"$\frac{1}{2}(a'_c+a_{ln'}+a_{fn'}+a_{ft'})$")
        _finish(a4, ylabel="q/p  [-]", title="(d) q/p and the half sums of anisotropies")
        fig.suptitle("anisotropies in the residual state (%s)" % size_note, fontsize=10)
        fig.tight_layout()
        save(fig, name)

    def p_other(name):
        fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.0))
        _errorbar(axes[0], etas, table, "a_p.initial", color="0.55", label="initial", ls=":")
        for at, grey in (("0.10", "0.75"), ("0.20", "0.6"), ("0.30", "0.45"), ("0.40", "0.3")):
            _errorbar(axes[0], etas, table, "a_p.at_" + at, color=grey, label=r"$\varepsilon_q$ = " + at, ls="--")
        _errorbar(axes[0], etas, table, "a_p", color="black", label="residual", ls="-")
        _paper_points(axes[0], "a_p")
        axes[0].axhline(0, color="0.5", lw=0.8)
        _finish(axes[0], ylabel=r"particle orientation anisotropy $a_p$  [-]", title="(a) particle orientations")
        _errorbar(axes[1], etas, table, "sliding_fraction", color="black", ls="-", label="residual")
        _finish(axes[1], ylabel="proportion of sliding contacts  [-]", title="(b) sliding contacts")
        _errorbar(axes[2], etas, table, "weak_fraction", color="#d62728", ls="-", label="residual")
        _paper_points(axes[2], "weak_fraction", mec="#d62728")
        _finish(axes[2], ylabel=r"proportion of weak forces ($f_n < \langle f_n \rangle$)  [-]",
                title="(c) weak network")
        fig.suptitle(size_note, fontsize=10)
        fig.tight_layout()
        save(fig, name)

    def p_types(name):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.0))
        for t in TYPE_NAMES:
            _errorbar(a1, etas, table, "k_" + t, color=TYPE_COLORS[t], label=r"$k_{%s}$" % t, ls="-")
            _paper_points(a1, "k_" + t, label=(t == "cc"), mec=TYPE_COLORS[t])
        a1.set_ylim(-0.03, 1.05)
        _finish(a1, ylabel="proportion of contacts  [-]", title="(a) contact types")
        _errorbar(a2, etas, table, "q_over_p", color="black", label="q/p (all)", ls="-")
        for t in TYPE_NAMES:
            _errorbar(a2, etas, table, "q_%s_over_p" % t, color=TYPE_COLORS[t], label=r"$q_{%s}/p$" % t, ls="-")
        a2.axhline(0, color="0.5", lw=0.8)
        _finish(a2, ylabel="partial shear stress  [-]", title="(b) shear stress by contact type")
        fig.suptitle("residual state (%s)" % size_note, fontsize=10)
        save(fig, name)

    def p_pdf(which):
        def f(name):
            fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2))
            npl.setup_pdf_axes(axes, r"$f_{n'}/\langle f_{n'}\rangle$" if which == "fn"
                               else r"$|f_{t'}|/\langle |f_{t'}|\rangle$")
            drawn = False
            for e in etas:
                runs = table[e]["_runs"]
                al = table[e][which + ".alpha"][0]
                be = table[e][which + ".beta"][0]
                first = True
                for r in runs:
                    pdf = npl.read_pdf_csv(os.path.join(r["path"], "pdf_%s.csv" % which))
                    if pdf is None:
                        warn("%s/pdf_%s.csv: missing; no pdf" % (r["path"], which))
                        continue
                    fit = npl.pdf_fit_lines(pdf, al if math.isfinite(al) else None, be if math.isfinite(be) else None)
                    npl.plot_force_pdf(axes, pdf, fit, color=eta_color(e), show_fit=first, fit_label=False,
                                       label=(r"$\eta$ = %.2f: $\alpha$ = %s, $\beta$ = %s" % (e, fmt(al, digits=2), fmt(be, digits=2)))
                                       if first else None)
                    first = False
                    drawn = True
            for ax in axes:
                ax.plot([], [], color="0.3", ls="-", label=r"fit $e^{-\alpha(f-1)}$, $f>1$")
                ax.plot([], [], color="0.3", ls="--", label=r"fit $f^{\beta}$, $f<1$")
                ax.legend(loc="upper right" if ax is axes[0] else "lower left", fontsize=7)
            what = "radial forces $f_{n'}$" if which == "fn" else "orthoradial forces $f_{t'}$"
            fig.suptitle("pdf of %s, pooled residual snapshots (%s)\nfaint: bins with < %d samples, not fitted"
                         % (what, size_note, npl.PDF_MIN_COUNT), fontsize=10, y=1.03)
            if drawn:
                save(fig, name)
            else:
                plt.close(fig)
        return f

    def p_network(e, mode):
        def f(name):
            runs = [r for r in runs_all if abs(r["eta"] - e) < 1e-6]
            if not runs:
                warn("no run with eta %.2f; no force-network picture %s" % (e, name))
                return
            run = runs[0]
            for path in reversed(npl.list_snapshots(run["path"])):
                try:
                    snap = npl.read_snapshot(path)
                    break
                except npl.InputError as ex:
                    warn(str(ex))
            else:
                warn("%s: no readable snapshot; no force-network picture" % run["path"])
                return
            eq = npl.snapshot_eps_q(snap)
            where = "%s; %s" % (npl.run_label(run["path"], run["summary"]),
                                (r"$\varepsilon_q$ = %.3f" % eq) if math.isfinite(eq) else os.path.basename(path))
            title = ("map of radial forces, strong black, weak red, floating particles white\n(%s)" % where
                     if mode == "strong_weak" else "force network by contact type\n(%s)" % where)
            fig, _ = npl.packing_figure(snap, mode, title)
            save(fig, name)
        return f

    def p_quasi_static(name):
        checked = [r for r in runs if r["summary"] and "quasi_static.passed" in r["summary"]]
        if not checked:
            warn("no summary.toml with the quasi-static check; no %s" % name)
            return
        fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(13.5, 4.0))
        for r in checked:
            s = r["summary"]
            colour = "#2ca02c" if fnum(s.get("quasi_static.passed")) == 1 else "#d62728"
            a1.plot(r["eta"], fnum(s.get("quasi_static.worst_wall_mean_deviation")), "o", color=colour)
            a2.plot(r["eta"], fnum(s.get("quasi_static.worst_wall_std")), "o", color=colour)
            a3.plot(r["eta"], fnum(s.get("quasi_static.sigma_xx_deviation")), "o", color=colour)
        for ax, bound, ylabel, title in (
                (a1, 0.05, r"max$_w$ |mean load / nominal $-$ 1|", "(a) walls' mean loads"),
                (a2, 0.10, r"max$_w$ std of load / nominal", "(b) walls' load fluctuations"),
                (a3, 0.02, r"|mean $\sigma_{xx}^{LW}/\sigma_0$ $-$ 1|", "(c) Love-Weber stress")):
            ax.axhline(bound, color="black", ls="--", lw=1.0, label="bound %.2f" % bound)
            ax.set_yscale("log")
            ax.plot([], [], "o", color="#2ca02c", label="run passed")
            ax.plot([], [], "o", color="#d62728", label="run failed")
            _finish(ax, ylabel=ylabel, title=title)
        fig.suptitle("quasi-static check of the residual state, one point per run (%s)" % size_note, fontsize=10)
        fig.tight_layout()
        save(fig, name)

    runs_all = runs
    job("quasi_static_vs_eta.png", p_quasi_static)
    job("q_over_p_vs_eps_q.png", p_qp)
    job("volumetric_strain_vs_eps_q.png", p_ep)
    job("sin_phi_vs_eta_alpha.png", p_sinphi)
    job("solid_fraction_vs_eta.png", p_nu)
    job("z_floating_vs_eta.png", p_z)
    job("P_c.png", p_pc)
    job("anisotropies_vs_eta.png", p_aniso)
    job("orientation_sliding_weak_vs_eta.png", p_other)
    job("contact_types_vs_eta.png", p_types)
    job("force_pdf_fn.png", p_pdf("fn"))
    job("force_pdf_ft.png", p_pdf("ft"))
    for e in network_etas:
        job("force_network_eta_%.2f_strong_weak.png" % e, p_network(e, "strong_weak"))
        job("force_network_eta_%.2f_types.png" % e, p_network(e, "types"))
    return written


def main(argv):
    parser = argparse.ArgumentParser(description="Compare a sweep of nscd biaxial runs with the paper.")
    parser.add_argument("sweep_dir")
    parser.add_argument("--network-etas", default="0.2,0.7",
                        help="etas of the force-network pictures (default 0.2,0.7, the paper's figure)")
    parser.add_argument("--previous", metavar="DIR",
                        help="an earlier sweep's folder (its comparison.md): list the trend verdicts that changed")
    args = parser.parse_args(argv)
    sweep = args.sweep_dir
    if not os.path.isdir(sweep):
        print("sweep_report.py: %s: no such sweep folder" % sweep, file=sys.stderr)
        return 2
    try:
        network_etas = [float(x) for x in args.network_etas.split(",") if x.strip()]
    except ValueError:
        print("sweep_report.py: --network-etas: expected numbers like 0.2,0.7", file=sys.stderr)
        return 2
    previous = None
    if args.previous:
        previous_md = os.path.join(args.previous, "comparison.md")
        if not os.path.isfile(previous_md):
            print("sweep_report.py: --previous: %s: no such file" % previous_md, file=sys.stderr)
            return 2
        previous = read_verdicts(previous_md)
        if not previous:
            print("sweep_report.py: --previous: %s: no verdicts under '## Comparison'" % previous_md, file=sys.stderr)
            return 2
    runs = find_runs(sweep)
    if not runs:
        print("sweep_report.py: %s: no run folders eta_E_seed_S with summary.toml or series.csv" % sweep,
              file=sys.stderr)
        return 2
    npl.apply_style()
    etas, table = aggregate(runs)
    sp = [table[e]["sin_phi"][0] for e in etas]
    fits = {"η": npl.linear_fit(etas, sp), "α": npl.linear_fit([1 / (1 - e) for e in etas], sp)}
    crossings = {
        "k_cs_k_cc": crossing(etas, [table[e]["k_cs"][0] for e in etas], [table[e]["k_cc"][0] for e in etas]),
        "q_cs_q_cc": crossing(etas, [table[e]["q_cs_over_p"][0] for e in etas],
                              [table[e]["q_cc_over_p"][0] for e in etas]),
    }
    particles = sorted({int(fnum(r["summary"].get("particles"))) for r in runs
                        if r["summary"] and math.isfinite(fnum(r["summary"].get("particles")))})
    seeds = max(len(table[e]["_runs"]) for e in etas)
    size_note = "N = %s, up to %d seed(s)" % ("/".join(map(str, particles)) or "?", seeds)

    written = [write_csv(os.path.join(sweep, "comparison.csv"), etas, table),
               write_runs_md(os.path.join(sweep, "runs.md"), run_costs(sweep))]
    written += make_plots(sweep, runs, etas, table, fits, network_etas, size_note)
    # the .md last, so that it lists every warning, the plots' included
    written.insert(1, write_md(os.path.join(sweep, "comparison.md"), runs, etas, table, fits, crossings,
                               previous, os.path.normpath(args.previous) if args.previous else ""))
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
