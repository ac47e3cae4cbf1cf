#pragma once
// The residual-state summary of one biaxial run (paper sections III-VII), written at
// the end of `nscd biaxial` (and by `nscd biaxial --summarize DIR`):
//
//   summary.toml   flat keys; NAME.mean / NAME.std are averages (population std) over the
//                  residual state; NAME.initial the value in the compacted state:
//     run:        eta, particles, seed, steps, seconds, solver_iterations.mean, solver_error.mean,
//                 residual.eps_q_begin, residual.eps_q_end, residual.samples, residual.snapshots
//     series:     sin_phi (= q/p), solid_fraction, z, floating_fraction, inertia_number,
//                 sliding_fraction (mean/std over the series samples of the residual window);
//                 solid_fraction.at_0.05 / at_0.10 / at_0.20 / at_0.30 / at_0.40 (interpolated; absent
//                 past the run's end); sin_psi.max (largest dilatancy over the run, window 0.02)
//                 and sin_psi.residual
//     snapshots:  a_p, a_c, a_ln, a_lt, a_fn, a_ft, half_sum, a_c_branch, a_ln_branch,
//                 a_fn_branch, a_ft_branch, half_sum_branch, q_over_p, weak_fraction,
//                 k_cc, k_cs, k_ss, q_cc_over_p, q_cs_over_p, q_ss_over_p, z_cc, z_cs, z_ss,
//                 a_c_cc, a_c_cs, a_c_ss (partial anisotropies), z_points (z with each
//                 side-side contact counted as two points, z + z_ss) (mean/std over the
//                 residual snapshots); P_c.0 ... P_c.12 (means); *.initial for
//                 solid_fraction, z, z_points, floating_fraction, a_p, a_c, k_cc, k_cs, k_ss, P_c.*
//                 a_p.at_0.10 / 0.20 / 0.30 / 0.40: a_p of the snapshot at that eps_q (absent past
//                 the run's end)
//     force pdfs: fn.alpha, fn.beta, ft.alpha, ft.beta: fits of the pooled residual samples of
//                 f_n'/<f_n'> and |f_t'|/<|f_t'|> (branch frame, paper section VI)
//   pdf_fn.csv, pdf_ft.csv   the pooled histograms: centre,density,count
//
// Residual state: ResidualRule::after_peak (the last half of the eps_q range after the
// peak of q/p; experiments/analysis.hpp); the snapshots whose eps_q lies in it.

#include <string>

namespace nscd {

struct BiaxialParameters;

// Reads DIR/series.csv and DIR/snapshots/*.h5 and writes DIR/summary.toml and the pdf
// CSVs (atomically). Throws cli::UsageError when the run is incomplete or unreadable.
void write_biaxial_summary(const BiaxialParameters& parameters, const std::string& folder);

}  // namespace nscd
