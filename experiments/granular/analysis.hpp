#pragma once
// Micromechanical analysis of one packing snapshot and of the time series of a
// biaxial test, as defined by Azema & Radjai, Phys. Rev. E 81, 051304 (2010),
// sections III-VII ("the paper" below; equation names are its LaTeX labels).
// Numerical core only: no I/O.
//
// Conventions (shared by every quantity below)
//   forces      f = r / h (formulation.md §1): contact a exerts F = (r_N n + r_T t) / h on
//               body i and -F on body j, n from j to i, t = (-n_y, n_x).
//   contact     a side-side (ss) pair of point contacts (same Contacts::group) is ONE
//               contact: resultant force F = sum of its points' forces, normal = the
//               normalised sum of their normals, f_n = F.n, f_t = F.t (section II.B).
//   particles   every body that is not a wall. Walls are boundary, not particles.
//   stress      compression positive; the principal stresses s1 >= s2, the major
//               direction theta_sigma in [0, pi) (angle of the s1 eigenvector with x).
//   "1" and "2" the indices 1, 2 of eq. (Aniso_values) are the components along the
//               major and minor principal STRESS directions e1 = (cos, sin) theta_sigma,
//               e2 = e1 rotated by +pi/2: the paper's coaxiality assumption
//               (Theta*_c = Theta_fn* = Theta_ft* = theta_sigma). This gives every
//               anisotropy its sign: positive when the tensor's major direction is along
//               the major stress direction (a_c, a_fn, a_ft > 0 and a_ln, a_lt < 0 in the
//               paper's sheared states) and makes partial anisotropies add up exactly.
//   angles      orientations of particles, contact normals and branch vectors are
//               taken modulo pi (no polarity), in [0, pi).
//
// Which contacts enter which quantity
//   stress      every point contact, walls included (the moment form of eq. (sigma));
//               so do the partial stresses by contact type, which therefore add up to
//               the total exactly (eq. sigmacc_cs_ff). Wall contacts take the type the
//               detection gave them (a disk on a wall is cs, a flat side on a wall ss).
//   network     force-bearing grouped contacts (f_n > force_bearing_threshold * mean
//               f_n) between two particles that are not floating, or a particle that is
//               not floating and a wall (Connectivity below says which particles float).
//               Connectivity (z, P(c), z_gamma, P_gamma(c)) counts contacts with walls as
//               well: a particle resting on a wall is held by it.
//   statistics  the network contacts between two particles: fabric and force tensors,
//               anisotropies, force samples, sliding, weak/strong networks, k_gamma. A
//               wall has no centre, hence no branch vector.

#include "contact/bodies.hpp"
#include "contact/contacts.hpp"

#include <Eigen/Dense>

#include <array>
#include <cstdint>
#include <vector>

namespace nscd {

// The inner faces of the four walls (m): the box of volume V = (x_max - x_min) (y_max - y_min).
struct BoxGeometry {
  double x_min, x_max, y_min, y_max;
  double width() const { return x_max - x_min; }   // l
  double height() const { return y_max - y_min; }  // h
  double area() const { return width() * height(); }
};

// Indices of the bodies whose shape is wall, in increasing order.
std::vector<int> wall_bodies(const Bodies& bodies);

// Body indices of the four walls of a box: exactly two horizontal and two vertical walls
// (theta = 0 or pi/2 modulo pi, within 1e-9 rad), the vertical ones told apart by x, the
// horizontal ones by y. Throws std::invalid_argument for any other set of walls.
struct BoxWalls {
  int left = -1, bottom = -1, right = -1, top = -1;
};
BoxWalls box_walls(const Bodies& bodies);

// The box of box_walls(): inner faces = wall centre line -+ its half thickness.
// Throws std::invalid_argument as box_walls() does.
BoxGeometry box_inner_faces(const Bodies& bodies);

// ---------------------------------------------------------------- strains (section III)
// Log strains of the box, compression positive:
//   eps_1 = -ln(h / h0)  (vertical; > 0 when the box is shortened)
//   eps_2 = -ln(l / l0)  (horizontal; < 0 when the box widens)
//   eps_q = eps_1 - eps_2                         (eq. qV, cumulative shear strain)
//   eps_p = eps_1 + eps_2 = -ln(V / V0)           (volumetric: > 0 = contraction,
//                                                  dilation shows as eps_p < 0)
// The paper's own signs are inconsistent (its eps_1 integral is ln(h/h0) < 0 while its
// eps_q is plotted positive, and its eps_p = ln(V/V0) is positive on dilation); the
// convention above keeps eps_q > 0 under compression; see dilatancy_sin_psi for psi.
struct Strains {
  double eps_1, eps_2, eps_q, eps_p;
};
Strains strains(const BoxGeometry& box, const BoxGeometry& box0);

// ------------------------------------------------------------------ stress (section III)
// Principal values and invariants of a 2x2 symmetric stress tensor:
// p = (s1 + s2)/2 (eq. p), q = (s1 - s2)/2 (eq. q), theta = major direction in [0, pi).
struct StressState {
  Eigen::Matrix2d tensor = Eigen::Matrix2d::Zero();
  double s1 = 0, s2 = 0, p = 0, q = 0, theta_sigma = 0;
};
StressState stress_state(const Eigen::Matrix2d& sigma);

// ---------------------------------------------------- fabric and force tensors (section V)
// Discrete forms of eq. (Chi_tensors) over the N statistics contacts (or a subset of
// them, still divided by the totals N, <l>, <f> so that partial tensors add up):
//   fabric  F      = (1/N) sum n (x) n
//   chi_ln         = (1/(N <l>)) sum l_n n (x) n        chi_lt = (1/(N <l>)) sum l_t n (x) t
//   chi_fn         = (1/(N <f>)) sum f_n n (x) n        chi_ft = (1/(N <f>)) sum f_t n (x) t
// in the contact frame (n, t): l_n = l.n, l_t = l.t, f_n = F.n, f_t = F.t, <l> = mean |l|,
// <f> = mean f_n; in the branch frame (n', t'): n' = l/|l|, t' = n' rotated by +pi/2,
// l_n' = |l|, l_t' = 0 (chi_lt' = 0), f_n' = F.n', f_t' = F.t', <f> = mean f_n'.
// l = x_i - x_j is the branch vector (from j's centre to i's, like n).
struct FabricTensors {
  Eigen::Matrix2d fabric = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d chi_ln = Eigen::Matrix2d::Zero(), chi_lt = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d chi_fn = Eigen::Matrix2d::Zero(), chi_ft = Eigen::Matrix2d::Zero();
};

// Anisotropies of one frame, eq. (Aniso_values), with X_1 - X_2 = e1.X.e1 - e2.X.e2 and
// the traces of the TOTAL tensors in the denominators:
//   a_c  = 2 (F_1 - F_2) / (F_1 + F_2)
//   a_ln = 2 (chi_ln_1 - chi_ln_2) / tr chi_ln - a_c
//   a_lt = 2 (chi_l_1 - chi_l_2) / tr chi_l - a_c - a_ln,    chi_l = chi_ln + chi_lt
//   a_fn = 2 (chi_fn_1 - chi_fn_2) / tr chi_fn - a_c
//   a_ft = 2 (chi_f_1 - chi_f_2) / tr chi_f - a_c - a_fn,    chi_f = chi_fn + chi_ft
// In the branch frame these are a'_c, a_ln', a_lt' = 0, a_fn', a_ft'.
struct FrameAnisotropies {
  double a_c = 0, a_ln = 0, a_lt = 0, a_fn = 0, a_ft = 0;
  // (1/2)(a_c + a_ln + a_lt + a_fn + a_ft): the estimate of q/p of eq. (q_p_aniso2).
  double half_sum() const { return 0.5 * (a_c + a_ln + a_lt + a_fn + a_ft); }
};

// ------------------------------------------------------------------------- the snapshot
// How the floating particles are found (section IV.B; see Connectivity).
enum class FloatingRemoval : std::uint8_t {
  single_pass,  // the paper's: a particle with fewer than 2 force-bearing contacts floats
  cascade,      // and the contacts of a floating particle then leave its neighbours' counts
};

// The headline connectivity (series.csv's z and floating_fraction, summary.toml's z, P_c,
// floating_fraction) uses the defaults below, the paper's definition: each side-side
// contact once, floating = fewer than two force-bearing contacts in one pass, a contact
// force-bearing when f_n > 0, z = sum_{c >= 2} c P(c). It is the definition the paper states
// for the values it reports (section IV.B: "floating particles with no force-bearing
// contact (i.e. with less than two active contacts) are thus removed from the
// statistics"; z = <c> = sum_{c=2} c P(c)), so it is the one to compare with them. The
// cascade (the 2-core of the force-bearing graph, which nscd used before) and a relative
// force threshold are reported beside it (PackingAnalysis::definitions): in a packing in
// static equilibrium they differ little, because a particle with a single force-bearing
// contact cannot be at rest; a large difference is itself a sign of a packing out of
// equilibrium, or of forces at the level of the solver's error.
struct AnalysisOptions {
  double friction = 0.5;                   // mu between particles (paper II.C)
  double sliding_tolerance = 1e-6;         // sliding when |f_t| >= mu f_n (1 - tolerance)
  double force_bearing_threshold = 0.0;    // force-bearing: f_n > this * mean f_n of all grouped contacts
  int min_contacts_non_floating = 2;       // fewer force-bearing contacts = floating (paper IV.B)
  FloatingRemoval floating_removal = FloatingRemoval::single_pass;
  // The small relative threshold of the alternative definitions (ConnectivityDefinitions):
  // f_n > 1 % of the mean f_n, far above round-off and the solver's error on a force.
  double relative_force_threshold = 1e-2;
  int orientation_bins = 36;               // histograms over [0, pi)
};

// Particle orientations (section IV.A): the axis m = (cos, sin) theta of each RCR
// (disks have none and are left out). The paper's harmonic fit (eq. fit_ap)
//   P(vartheta) = (1/2pi) (1 + a_p cos 2(vartheta - theta_sigma))
// has the least-squares (Fourier) solution a_p = 2 <cos 2(vartheta - theta_sigma)>:
// a_p < 0 when the particles lie across the major stress direction (horizontal under
// vertical compression). The free fit (1 + a cos 2(vartheta - theta_p)) gives
// magnitude = 2 |<exp(2 i vartheta)>| and theta_p = arg<exp(2 i vartheta)> / 2 in [0, pi).
struct OrientationStatistics {
  int particles = 0;              // RCR particles counted
  std::vector<double> histogram;  // N_p(vartheta) / N_p per bin of [0, pi)
  double a_p = 0;
  double magnitude = 0, theta_p = 0;
};
OrientationStatistics particle_orientations(const Bodies& bodies, double theta_sigma, int bins);

// Connectivity (section IV.B). A particle with fewer than min_contacts_non_floating
// force-bearing contacts is floating (an ss pair once, a wall contact once).
//   single_pass  that is all: c_i = the force-bearing contacts of particle i, those with
//                a floating neighbour included (the paper's definition)
//   cascade      a floating particle's contacts then leave its neighbours' counts, which
//                may leave a neighbour floating in turn, until none changes: the 2-core of
//                the force-bearing contact graph, walls kept; c_i = i's contacts in it
//   z      = <c> over the non-floating particles = sum_{c >= 2} c P(c); with the cascade
//          also = (2 N_pp + N_pw) / N_p (N_pp particle-particle, N_pw particle-wall
//          network contacts); in one pass a contact with a floating particle counts for
//          its other end only
//   P(c)   fraction of the non-floating particles with exactly c contacts; P(0) = P(1) = 0
struct Connectivity {
  int particles = 0;            // all particles (bodies that are not walls)
  int floating = 0;             // floating particles
  double floating_fraction = 0; // floating / particles
  int particle_contacts = 0;    // N_pp: network contacts between two particles
  int wall_contacts = 0;        // N_pw: network contacts of a particle with a wall
  double z = 0;
  std::vector<double> P_c;      // P_c[c]
  std::vector<unsigned char> is_floating;  // per body; 0 for walls
};

// The connectivity under four definitions (floating removal x force threshold), each
// side-side contact counted once in all of them:
//   paper              single pass, f_n > 0 (the headline's default)
//   paper_threshold    single pass, f_n > relative_force_threshold * mean f_n
//   cascade            cascade, f_n > 0
//   cascade_threshold  cascade, f_n > relative_force_threshold * mean f_n
struct ConnectivityDefinitions {
  Connectivity paper, paper_threshold, cascade, cascade_threshold;
};

// One contact type gamma in {cc, cs, ss} (section VII).
struct ContactTypeStatistics {
  double k = 0;                       // k_gamma: share of the statistics contacts
  Eigen::Matrix2d stress = Eigen::Matrix2d::Zero();  // sigma_gamma (eq. sigmacc_cs_ff), symmetric
  double p_over_p = 0;                // p_gamma / p  (p_gamma = tr sigma_gamma / 2)
  double q_over_p = 0;                // q_gamma / p, q_gamma = (e1.s_g.e1 - e2.s_g.e2)/2: sum_gamma q_gamma = q
  FrameAnisotropies contact_frame;    // partial anisotropies a_{c gamma}, ... (eq. q_p_aniso3)
  FrameAnisotropies branch_frame;     // a'_{c gamma}, a_{fn' gamma}, a_{ft' gamma}, ...
  double z = 0;                       // z_gamma = <c_gamma> over non-floating particles (the contacts z counts); sum = z
  std::vector<double> P_c;            // P_gamma(c): fraction of non-floating particles with c gamma contacts
};

// Force samples of the statistics contacts, each normalised by its mean as in
// section VI: f_n/<f_n>, |f_t|/<|f_t|> (contact frame), f_n'/<f_n'>, |f_t'|/<|f_t'|>
// (branch frame: the radial and orthoradial forces of eqs. strong_fn, strong_ft), one
// entry per statistics contact, in the same order in the four vectors.
struct ForceSamples {
  std::vector<double> normal, tangential, radial, orthoradial;
  double mean_normal = 0, mean_abs_tangential = 0, mean_radial = 0, mean_abs_orthoradial = 0;  // N
};

// Weak and strong networks (section VI): weak = f_n < <f_n> over the statistics
// contacts. sigma_weak + sigma_strong = the statistics contacts' share of sigma (wall
// contacts belong to neither); p and q of each are normalised by the total p, q by
// projection on the total stress frame as for the contact types.
struct NetworkSplit {
  double weak_fraction = 0;         // proportion of weak normal forces
  double weak_fraction_radial = 0;  // proportion with f_n' < <f_n'>
  Eigen::Matrix2d stress_weak = Eigen::Matrix2d::Zero(), stress_strong = Eigen::Matrix2d::Zero();
  double p_weak_over_p = 0, q_weak_over_p = 0, p_strong_over_p = 0, q_strong_over_p = 0;
  std::array<double, 3> types_weak{}, types_strong{};  // k_cc, k_cs, k_ss within each network
};

struct PackingAnalysis {
  // Stress, eq. (M) and (sigma): sigma = (1/V) sum_particles M^i, with the particle moment
  // M^i = -sum_{c in i} F^c (x) (x_c - x_i) (F^c the force on i, x_c the contact point; the
  // minus makes compression positive), then symmetrised. Between two particles a contact
  // adds F (x) (x_i - x_j) = f (x) l, the branch-vector form; a wall contact adds only its
  // particle's part. V = box area.
  StressState stress;
  double solid_fraction = 0;       // nu = sum of particle areas / V; RCR area pi R'^2 + 2 R' L (formulation.md §6)

  int grouped_contacts = 0;        // all contacts, an ss pair once
  int force_bearing_contacts = 0;  // of which force-bearing (before removing floating particles)
  int statistics_contacts = 0;     // N: network contacts between two particles
  Connectivity connectivity;       // with the options' definition
  ConnectivityDefinitions definitions;

  OrientationStatistics orientations;
  std::vector<double> contact_orientations;  // P(theta): fraction of statistics contacts per bin of n's angle
  std::vector<double> branch_orientations;   // P(theta'): same for n'

  FabricTensors contact_tensors, branch_tensors;
  FrameAnisotropies contact_frame, branch_frame;  // a_c ... a_ft and a'_c ... a_ft'
  double theta_c = 0, theta_c_branch = 0;         // major directions of F and F' in [0, pi)
  double q_over_p = 0;                            // to compare with the half sums (eq. q_p_aniso2)

  // |f_t| >= mu f_n (1 - tol) among the statistics contacts, an ss pair by its resultant (section V)
  double sliding_fraction = 0;
  ForceSamples forces;
  NetworkSplit networks;
  std::array<ContactTypeStatistics, 3> types;  // indexed by ContactType: cc, cs, ss
};

// Throws std::invalid_argument when time_step <= 0, the box has no area, orientation_bins
// < 1, or a contact's group is not a group leader of the same body pair (Contacts::group).
PackingAnalysis analyze_packing(const Bodies& bodies, const Contacts& contacts, double time_step,
                                const BoxGeometry& box, const AnalysisOptions& options = {});

// ------------------------------------------------------------- force pdfs (section VI)
// The paper writes (eq. strong_fn, strong_ft), f normalised by its mean:
//   P(f) ~ exp(-alpha (1 - f))   f > 1      and      P(f) ~ f^beta   f < 1
// with alpha > 0 (1.69 for f_n' at eta = 0) for a FALL-OFF: the printed exponent has a
// sign slip; what is fitted is P(f) = P_above exp(-alpha (f - 1)), alpha > 0 the decay
// rate, and P(f) = P_below f^beta (beta = 0.13 at eta = 0, -0.49 at eta = 0.7), each
// with its own prefactor (the value at f = 1 from that side).
// Histogram: density = count / (total samples * bin width); log-spaced bins on
// [lowest_force, 1), linear bins of bin_width_above from 1 to the largest sample.
// Samples below lowest_force (zero and negative ones too) count in the total but fall
// in no bin. Each fit is a least-squares fit of ln(density) against ln(f) (below) or f
// (above) over the bins with at least min_count samples, weighted by the count (the
// inverse variance of ln(count)), minimised with NLopt's L-BFGS (LD_LBFGS). A side with
// fewer than two usable bins gives NaN.
struct PdfFitOptions {
  double lowest_force = 1e-2;
  int log_bins_below = 20;
  double bin_width_above = 0.2;
  int min_count = 10;
};
struct PdfBin {
  double centre;   // geometric centre below the mean, arithmetic above
  double density;
  int count;
};
struct PdfFit {
  double exponential_rate = 0;   // alpha: P ~ exp(-alpha f) above the mean
  double power_exponent = 0;     // beta: P ~ f^beta below the mean
  double density_above = 0;      // P_above: the exponential's value at f = 1
  double density_below = 0;      // P_below: the power law's value at f = 1
  int bins_above = 0, bins_below = 0;  // bins used by each fit
  std::vector<PdfBin> histogram;       // bins below the mean, then above
};
PdfFit fit_force_pdf(const std::vector<double>& samples_normalised, const PdfFitOptions& options = {});

// ------------------------------------------------------------ time series (section III)
// Dilatancy, sin psi = d eps_p / d eps_q in the paper, with psi > 0 while the packing
// dilates (phi ~ phi* + psi, eq. stressdilatancy). With this file's eps_p (> 0 =
// contraction) that is sin psi = -d eps_p / d eps_q: minus the least-squares slope of
// eps_p against eps_q over the samples with eps_q in [eps_q_begin, eps_q_end]. NaN
// with fewer than two distinct eps_q there.
double dilatancy_sin_psi(const std::vector<double>& eps_q, const std::vector<double>& eps_p, double eps_q_begin,
                         double eps_q_end);
// The same at every sample, over the window [eps_q[k] - width/2, eps_q[k] + width/2].
std::vector<double> dilatancy_sin_psi_series(const std::vector<double>& eps_q, const std::vector<double>& eps_p,
                                             double window_width);

// The residual state (section III, sin phi* = (q/p)*): the samples kept by the rule.
//   after_peak     eps_q >= eps_peak + (1 - fraction_after_peak) (eps_last - eps_peak),
//                  the last fraction_after_peak of the eps_q range after the peak of q/p
//                  (default: the last half); eps_last = the largest eps_q
//   eps_q_at_least eps_q >= eps_q_min
enum class ResidualRule { after_peak, eps_q_at_least };
struct ResidualWindowOptions {
  ResidualRule rule = ResidualRule::after_peak;
  double fraction_after_peak = 0.5;
  double eps_q_min = 0.2;
};
std::vector<int> residual_window(const std::vector<double>& eps_q, const std::vector<double>& q_over_p,
                                 const ResidualWindowOptions& options = {});

// Mean and standard deviation (population, 1/n: the paper's error bars) of the samples
// `indices` of a series; NaN for an empty set.
struct SeriesStatistics {
  double mean = 0, std_dev = 0;
  int samples = 0;
};
SeriesStatistics series_statistics(const std::vector<double>& series, const std::vector<int>& indices);

}  // namespace nscd
