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
//     quasi-static check (experiments/granular/quasi_static.hpp; residual window of the series):
//                 left_load_ratio, bottom_load_ratio, right_load_ratio, top_load_ratio (each wall's
//                 load over its nominal load), sigma_xx_over_sigma0, sigma_xx_over_wall,
//                 sigma_yy_over_wall, kinetic_over_pV (mean/std); kinetic_over_pV.max;
//                 unconverged_steps.total (solver steps of the shear whose status is not
//                 converged), unconverged_steps.residual (of them, in the residual window),
//                 unconverged_error.max / .residual_max (their largest error);
//                 quasi_static.walls_mean_ok, walls_std_ok, sigma_xx_ok, passed (1 or 0) with
//                 the figures judged (worst_wall_mean_deviation, worst_wall_std,
//                 sigma_xx_deviation) and the bounds (wall_mean_bound, wall_std_bound,
//                 sigma_xx_bound). Absent for a series.csv written before the check existed.
//     definitions: z, P(c) and the floating fraction under the four definitions of
//                 ConnectivityDefinitions (experiments/granular/analysis.hpp), X = paper, paper_threshold,
//                 cascade, cascade_threshold: z.X, floating_fraction.X (mean/std over the residual
//                 snapshots, and .initial), P_c.0.X ... P_c.12.X (means). The headline z, P_c.*
//                 and floating_fraction use the paper's (single pass, f_n > 0; why: AnalysisOptions).
//     force pdfs: fn.alpha, fn.beta, ft.alpha, ft.beta: fits of the pooled residual samples of
//                 f_n'/<f_n'> and |f_t'|/<|f_t'|> (branch frame, paper section VI)
//   pdf_fn.csv, pdf_ft.csv   the pooled histograms: centre,density,count
//
// Residual state: ResidualRule::after_peak (the last half of the eps_q range after the
// peak of q/p; experiments/granular/analysis.hpp); the snapshots whose eps_q lies in it.

#include <string>

namespace nscd {

struct BiaxialParameters;

// Reads DIR/series.csv and DIR/snapshots/*.h5 and writes DIR/summary.toml and the pdf
// CSVs (atomically). Returns one line: the quasi-static check's verdict ("quasi-static
// check of the residual state passed" or "... failed: what"), or why there is none.
// Throws InputError when the run is incomplete or unreadable.
std::string write_biaxial_summary(const BiaxialParameters& parameters, const std::string& folder);

}  // namespace nscd
