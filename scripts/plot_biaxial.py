#!/usr/bin/python3
"""Plots of one `nscd biaxial` run folder (experiments/granular/biaxial.hpp), written to RUN_DIR/plots/:

  q_over_p.png               q/p against eps_q (residual window and (q/p)* from summary.toml if present)
  volumetric_strain.png      -eps_p (dilation > 0) against eps_q
  solid_fraction_z.png       solid fraction nu and coordination number z against eps_q
  contact_types.png          proportions k_cc, k_cs, k_ss against eps_q
  quasi_static.png           the quasi-static check: wall loads over nominal, Love-Weber stress
                             over sigma0 and the wall stresses, E_kin/(pV), unconverged solver
                             steps, and the residual state's verdict from summary.toml
  force_network_types.png    the packing (true shapes) with the force network coloured by contact type
  force_network_strong_weak.png   the same, radial forces, strong (f > <f>) black, weak red,
                             floating particles white (the paper's "map of radial forces")
  force_pdf_fn.png, force_pdf_ft.png   pdfs of f_n'/<f_n'> and |f_t'|/<|f_t'|> (log-linear and
                             log-log) with the fitted laws (only when pdf_fn.csv / pdf_ft.csv exist)

usage: plot_biaxial.py RUN_DIR [--snapshot FILE]
  --snapshot FILE   the snapshot for the packing pictures (default: the last of RUN_DIR/snapshots/)

Prints the files written, one per line. Missing folder or series.csv (or an unreadable
--snapshot): one line on stderr, exit 2, nothing written. A plot that fails is reported on
stderr and the others are still written (exit 1).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

import nscd_plots as np_  # noqa: E402
from nscd_plots import TYPE_COLORS, TYPE_LABELS, TYPE_NAMES, warn, write_png  # noqa: E402

EPS_Q_LABEL = r"shear strain $\varepsilon_q = \varepsilon_1 - \varepsilon_2$"


def _residual_band(ax, summary):
    a = np_.summary_value(summary, "residual.eps_q_begin")
    b = np_.summary_value(summary, "residual.eps_q_end")
    if np.isfinite(a) and np.isfinite(b) and b > a:
        ax.axvspan(a, b, color="0.85", alpha=0.6, lw=0, zorder=0, label="residual window")


def plot_q_over_p(series, summary, label, path):
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    _residual_band(ax, summary)
    ax.plot(series["eps_q"], series["q_over_p"], color="black", label="q/p")
    s = np_.summary_value(summary, "sin_phi")
    if np.isfinite(s):
        sd = np_.summary_value(summary, "sin_phi.std", 0.0)
        ax.axhline(s, color="#d62728", ls="--", lw=1.1,
                   label=r"$\sin\varphi^* = (q/p)^*$ = %.3f $\pm$ %.3f" % (s, sd))
    ax.set_xlabel(EPS_Q_LABEL)
    ax.set_ylabel("normalised shear stress q/p  [-]")
    ax.set_title("q/p against shear strain (%s)" % label)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(loc="best")
    return write_png(fig, path)


def plot_volumetric(series, summary, label, path):
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    _residual_band(ax, summary)
    ax.plot(series["eps_q"], -series["eps_p"], color="black", label=r"$-\varepsilon_p$")
    ax.axhline(0, color="0.5", lw=0.8)
    text = []
    for key, name in (("sin_psi.max", r"max $\sin\psi$"), ("sin_psi.residual", r"residual $\sin\psi$")):
        v = np_.summary_value(summary, key)
        if np.isfinite(v):
            text.append("%s = %.3f" % (name, v))
    if text:
        ax.text(0.02, 0.97, "\n".join(text), transform=ax.transAxes, va="top", fontsize=8,
                bbox=dict(facecolor="white", edgecolor="0.8"))
    ax.set_xlabel(EPS_Q_LABEL)
    ax.set_ylabel(r"volumetric strain $-\varepsilon_p = \ln(V/V_0)$  (dilation > 0)")
    ax.set_title("volumetric strain (%s)" % label)
    ax.set_xlim(left=0)
    ax.legend(loc="lower right")
    return write_png(fig, path)


def plot_fraction_z(series, summary, label, path):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.0, 5.6), sharex=True)
    for ax in (a1, a2):
        _residual_band(ax, summary)
    a1.plot(series["eps_q"], series["solid_fraction"], color="black", label=r"solid fraction $\nu$")
    a1.set_ylabel(r"solid fraction $\nu$  [-]")
    a1.set_title(r"solid fraction and coordination number (%s)" % label)
    a1.legend(loc="upper right")
    a2.plot(series["eps_q"], series["z"], color="#1f77b4", label="z (floating particles removed)")
    if "floating_fraction" in series:
        ax3 = a2.twinx()
        ax3.grid(False)
        ax3.plot(series["eps_q"], 100 * series["floating_fraction"], color="#7f7f7f", lw=1.0, ls=":",
                 label="floating particles")
        ax3.set_ylabel("floating particles  [%]", color="#7f7f7f")
        ax3.tick_params(axis="y", colors="#7f7f7f")
        h1, l1 = a2.get_legend_handles_labels()
        h2, l2 = ax3.get_legend_handles_labels()
        a2.legend(h1 + h2, l1 + l2, loc="upper right")
    else:
        a2.legend(loc="upper right")
    a2.set_ylabel("coordination number z  [-]")
    a2.set_xlabel(EPS_Q_LABEL)
    a2.set_xlim(left=0)
    return write_png(fig, path)


def plot_types(series, summary, label, path):
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    _residual_band(ax, summary)
    for name in TYPE_NAMES:
        key = "k_" + name
        if key in series:
            ax.plot(series["eps_q"], series[key], color=TYPE_COLORS[name], label=r"$k_{%s}$ %s" % (name, TYPE_LABELS[name]))
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(EPS_Q_LABEL)
    ax.set_ylabel("proportion of contacts  [-]")
    ax.set_title("contact types (%s)" % label)
    ax.set_xlim(left=0)
    ax.legend(loc="center right")
    return write_png(fig, path)


QS_COLUMNS = ["left_load_ratio", "bottom_load_ratio", "right_load_ratio", "top_load_ratio", "sigma_xx_over_sigma0",
              "sigma_xx_over_wall", "sigma_yy_over_wall", "kinetic_over_pV", "unconverged_steps", "unconverged_error_max"]


def quasi_static_verdict(summary):
    """'passed', 'failed (what)' or None, from summary.toml's quasi_static.* keys."""
    if not summary or "quasi_static.passed" not in summary:
        return None
    if np_.summary_value(summary, "quasi_static.passed") == 1:
        return "passed"
    why = [name for key, name in (("quasi_static.walls_mean_ok", "wall mean"), ("quasi_static.walls_std_ok", "wall std"),
                                  ("quasi_static.sigma_xx_ok", r"$\sigma_{xx}$")) if np_.summary_value(summary, key) != 1]
    return "failed (%s)" % ", ".join(why)


def plot_quasi_static(series, summary, label, path):
    """The quasi-static check's series (experiments/granular/quasi_static.hpp) and its verdict."""
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 7.5), sharex=True)
    (a1, a2), (a3, a4) = axes
    for ax in axes.flat:
        _residual_band(ax, summary)
    eq = series["eps_q"]
    for name, colour in (("left", "#1f77b4"), ("right", "#d62728"), ("bottom", "#2ca02c"), ("top", "#9467bd")):
        a1.plot(eq, series[name + "_load_ratio"], color=colour, lw=0.8, label=name)
    a1.axhspan(0.95, 1.05, color="#2ca02c", alpha=0.12, lw=0, label="mean bound (5 %)")
    a1.axhline(1.0, color="black", lw=0.8)
    a1.set_ylabel("wall load / nominal load  [-]")
    a1.set_title("(a) wall loads (left, right: over $\\sigma_0 h$; bottom, top: over their mean)", fontsize=9)
    a1.legend(loc="upper right", fontsize=7, ncol=2)
    a2.plot(eq, series["sigma_xx_over_sigma0"], color="black", lw=0.8, label=r"$\sigma^{LW}_{xx}/\sigma_0$")
    a2.plot(eq, series["sigma_xx_over_wall"], color="#1f77b4", lw=0.8, label=r"$\sigma^{LW}_{xx}/\sigma^{walls}_{xx}$")
    a2.plot(eq, series["sigma_yy_over_wall"], color="#ff7f0e", lw=0.8, label=r"$\sigma^{LW}_{yy}/\sigma^{walls}_{yy}$")
    a2.axhspan(0.98, 1.02, color="#2ca02c", alpha=0.12, lw=0, label=r"$\sigma_{xx}$ bound (2 %)")
    a2.axhline(1.0, color="black", lw=0.8)
    a2.set_ylabel("ratio  [-]")
    a2.set_title("(b) contact (Love-Weber) stress against the walls", fontsize=9)
    a2.legend(loc="upper right", fontsize=7)
    ek = np.asarray(series["kinetic_over_pV"], dtype=float)
    a3.semilogy(eq, np.where(ek > 0, ek, np.nan), color="black", lw=0.8)
    a3.set_ylabel(r"$E_{kin} / (p V)$  [-]")
    a3.set_xlabel(EPS_Q_LABEL)
    a3.set_title("(c) kinetic energy", fontsize=9)
    a4.step(eq, series["unconverged_steps"], where="post", color="#d62728", lw=0.8,
            label="unconverged steps per row")
    a4.set_ylabel("unconverged solver steps per series row", color="#d62728")
    a4.set_xlabel(EPS_Q_LABEL)
    err = np.asarray(series["unconverged_error_max"], dtype=float)
    if np.any(err > 0):
        a5 = a4.twinx()
        a5.grid(False)
        a5.semilogy(eq, np.where(err > 0, err, np.nan), ".", color="0.4", ms=2, label="their largest error")
        a5.set_ylabel("largest error of those steps", color="0.4")
    a4.set_title("(d) unconverged solver steps", fontsize=9)
    verdict = quasi_static_verdict(summary)
    fig.suptitle("quasi-static check (%s): residual state %s" % (label, verdict or "not judged (no summary)"),
                 fontsize=10)
    fig.tight_layout()
    return write_png(fig, path)


def plot_pdf(pdf, summary, which, label, path):
    """which: 'fn' (radial f_n') or 'ft' (orthoradial |f_t'|)."""
    alpha = np_.summary_value(summary, which + ".alpha")
    beta = np_.summary_value(summary, which + ".beta")
    fit = np_.pdf_fit_lines(pdf, alpha if np.isfinite(alpha) else None, beta if np.isfinite(beta) else None)
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
    np_.setup_pdf_axes(axes, r"$f_{n'}/\langle f_{n'}\rangle$" if which == "fn"
                       else r"$|f_{t'}|/\langle |f_{t'}|\rangle$")
    np_.plot_force_pdf(axes, pdf, fit, color="black", label="pooled residual snapshots")
    src = "summary.toml" if np.isfinite(alpha) or np.isfinite(beta) else "fitted here"
    name = "radial forces $f_{n'}$" if which == "fn" else "orthoradial forces $f_{t'}$"
    fig.suptitle("pdf of %s (%s; exponents: %s)" % (name, label, src), fontsize=10)
    axes[0].legend(loc="upper right")
    axes[1].legend(loc="lower left")
    return write_png(fig, path)


def main(argv):
    parser = argparse.ArgumentParser(description="Plots of one nscd biaxial run folder.")
    parser.add_argument("run_dir")
    parser.add_argument("--snapshot", help="snapshot for the packing pictures (default: the last one)")
    args = parser.parse_args(argv)
    run_dir = args.run_dir

    # --- validate everything before writing anything
    if not os.path.isdir(run_dir):
        print("plot_biaxial.py: %s: no such run folder" % run_dir, file=sys.stderr)
        return 2
    try:
        series = np_.read_series(os.path.join(run_dir, "series.csv"))
    except np_.InputError as e:
        print("plot_biaxial.py: %s" % e, file=sys.stderr)
        return 2
    snap = None
    if args.snapshot:
        try:
            snap = np_.read_snapshot(args.snapshot)
        except np_.InputError as e:
            print("plot_biaxial.py: %s" % e, file=sys.stderr)
            return 2
    else:
        for path in reversed(np_.list_snapshots(run_dir)):
            try:
                snap = np_.read_snapshot(path)
                break
            except np_.InputError as e:
                warn("%s; trying an earlier snapshot" % e)
        if snap is None:
            warn("%s: no readable snapshot, no packing pictures" % os.path.join(run_dir, "snapshots"))

    try:
        summary = np_.read_summary(run_dir)
    except (OSError, UnicodeDecodeError) as e:
        warn("%s: unreadable (%s); plotting without it" % (os.path.join(run_dir, "summary.toml"), e))
        summary = None
    parameters = np_.read_flat_toml(os.path.join(run_dir, "parameters.toml"))
    label = np_.run_label(run_dir, summary, parameters)

    np_.apply_style()
    out = os.path.join(run_dir, "plots")
    os.makedirs(out, exist_ok=True)
    written, failed = [], 0

    jobs = []
    for name, needs, fn in (("q_over_p.png", ["q_over_p"], plot_q_over_p),
                            ("volumetric_strain.png", ["eps_p"], plot_volumetric),
                            ("solid_fraction_z.png", ["solid_fraction", "z"], plot_fraction_z),
                            ("contact_types.png", ["k_cc", "k_cs", "k_ss"], plot_types),
                            ("quasi_static.png", QS_COLUMNS, plot_quasi_static)):
        missing = [c for c in needs if c not in series]
        if missing:
            warn("%s: no column %s; %s not drawn" % (os.path.join(run_dir, "series.csv"), ", ".join(missing), name))
            continue
        jobs.append((name, lambda p, fn=fn: fn(series, summary, label, p)))
    if snap is not None:
        eq = np_.snapshot_eps_q(snap)
        where = os.path.basename(snap["path"]) + (r", $\varepsilon_q$ = %.3f" % eq if np.isfinite(eq) else "")

        def network_types(p):
            fig, _ = np_.packing_figure(snap, "types", "force network by contact type (%s; %s)\n"
                                        "line width proportional to the normal force" % (label, where))
            return write_png(fig, p)

        def network_sw(p):
            fig, info = np_.packing_figure(snap, "strong_weak", "radial forces: strong black, weak red (%s; %s)\n"
                                           "line width proportional to the radial force" % (label, where))
            return write_png(fig, p)

        jobs += [("force_network_types.png", network_types), ("force_network_strong_weak.png", network_sw)]
    for which in ("fn", "ft"):
        pdf = np_.read_pdf_csv(os.path.join(run_dir, "pdf_%s.csv" % which))
        if pdf is not None:
            jobs.append(("force_pdf_%s.png" % which, lambda p, pdf=pdf, w=which: plot_pdf(pdf, summary, w, label, p)))

    for name, job in jobs:
        try:
            written.append(job(os.path.join(out, name)))
        except Exception as e:  # one bad plot must not cost the others
            failed += 1
            print("plot_biaxial.py: %s: %s: %s" % (os.path.join(out, name), type(e).__name__, e), file=sys.stderr)
            plt.close("all")
    for path in written:
        print(path)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
