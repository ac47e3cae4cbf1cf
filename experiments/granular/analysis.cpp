#include "experiments/granular/analysis.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace nscd {

namespace {

constexpr double pi = 3.14159265358979323846;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();
using Eigen::Matrix2d;
using Eigen::Vector2d;

constexpr int type_index(ContactType type) { return static_cast<int>(type); }

Vector2d perpendicular(const Vector2d& n) { return {-n.y(), n.x()}; }  // n rotated by +pi/2

Matrix2d symmetric_part(const Matrix2d& m) { return 0.5 * (m + m.transpose()); }

double angle_modulo_pi(double angle) {
  double a = std::fmod(angle, pi);
  if (a < 0.0) a += pi;
  return a >= pi ? 0.0 : a;
}

int angle_bin(double angle, int bins) {
  return std::min(bins - 1, static_cast<int>(angle_modulo_pi(angle) / pi * bins));
}

double ratio_or_zero(double numerator, double denominator) {
  return denominator != 0.0 ? numerator / denominator : 0.0;
}

// The stress-frame basis: e1 along the major principal stress direction, e2 = e1 rotated by +pi/2.
struct StressFrame {
  Vector2d e1, e2;
  explicit StressFrame(double theta_sigma)
      : e1(std::cos(theta_sigma), std::sin(theta_sigma)), e2(perpendicular(e1)) {}
  // X_1 - X_2 of eq. (Aniso_values): components along the principal stress directions.
  double difference(const Matrix2d& x) const { return e1.dot(x * e1) - e2.dot(x * e2); }
};

// One contact of the statistics: the resultant of its point contacts (an ss pair once).
struct GroupedContact {
  int i = 0, j = 0;
  ContactType type = ContactType::cc;
  Vector2d force = Vector2d::Zero();   // on i (N)
  Vector2d normal = Vector2d::Zero();  // unit, from j to i
  bool with_wall = false;
  bool force_bearing = false;
  bool counted = false;     // counted in the c of its non-floating ends (Connectivity)
  bool in_network = false;  // force-bearing and between non-floating particles (or a wall)
};

std::vector<GroupedContact> group_contacts(const Bodies& bodies, const Contacts& contacts, double time_step) {
  const int n = contacts.size();
  std::vector<int> grouped_index(n, -1);
  std::vector<GroupedContact> grouped;
  for (int a = 0; a < n; ++a) {
    const int leader = contacts.group[a];
    if (leader < 0 || leader >= n || contacts.group[leader] != leader ||
        contacts.body_i[leader] != contacts.body_i[a] || contacts.body_j[leader] != contacts.body_j[a])
      throw std::invalid_argument("analysis: contact " + std::to_string(a) + " has group " +
                                  std::to_string(leader) + ", which is not a group leader of the same body pair");
    if (leader != a) continue;
    grouped_index[a] = static_cast<int>(grouped.size());
    GroupedContact g;
    g.i = contacts.body_i[a];
    g.j = contacts.body_j[a];
    g.type = contacts.type[a];
    g.with_wall = bodies.shape[g.i] == ShapeKind::wall || bodies.shape[g.j] == ShapeKind::wall;
    grouped.push_back(g);
  }
  for (int a = 0; a < n; ++a) {
    GroupedContact& g = grouped[grouped_index[contacts.group[a]]];
    const Vector2d normal(contacts.nx[a], contacts.ny[a]);
    g.force += (contacts.rn[a] * normal + contacts.rt[a] * perpendicular(normal)) / time_step;
    g.normal += normal;
  }
  for (GroupedContact& g : grouped) g.normal.normalize();
  return grouped;
}

bool is_particle(const Bodies& bodies, int b) { return bodies.shape[b] != ShapeKind::wall; }

// Marks the force-bearing contacts and finds the floating particles, in one pass or by
// the cascade (see Connectivity in the header); sets counted and in_network and returns
// the connectivity.
Connectivity connectivity_of(const Bodies& bodies, std::vector<GroupedContact>& grouped, double threshold_force,
                             int min_contacts, FloatingRemoval removal) {
  const int body_count = bodies.size();
  std::vector<int> count(body_count, 0);
  for (GroupedContact& g : grouped) {
    g.force_bearing = g.force.dot(g.normal) > threshold_force;
    g.counted = g.in_network = g.force_bearing;
    if (!g.force_bearing) continue;
    if (is_particle(bodies, g.i)) ++count[g.i];
    if (is_particle(bodies, g.j)) ++count[g.j];
  }
  // Contacts of each body (compressed rows).
  std::vector<int> row_start(body_count + 1, 0);
  for (int b = 0; b < body_count; ++b) row_start[b + 1] = row_start[b] + count[b];
  std::vector<int> row_contacts(row_start.back());
  std::vector<int> fill(row_start.begin(), row_start.end() - 1);
  for (int c = 0; c < static_cast<int>(grouped.size()); ++c) {
    const GroupedContact& g = grouped[c];
    if (!g.force_bearing) continue;
    if (is_particle(bodies, g.i)) row_contacts[fill[g.i]++] = c;
    if (is_particle(bodies, g.j)) row_contacts[fill[g.j]++] = c;
  }

  Connectivity out;
  out.is_floating.assign(body_count, 0);
  std::vector<int> pending;
  for (int b = 0; b < body_count; ++b) {
    if (!is_particle(bodies, b)) continue;
    ++out.particles;
    if (count[b] < min_contacts) {
      out.is_floating[b] = 1;
      pending.push_back(b);
    }
  }
  // Single pass: the contacts of a floating particle leave the network but stay in the
  // count of their other end.
  if (removal == FloatingRemoval::single_pass) {
    pending.clear();
    for (GroupedContact& g : grouped)
      g.in_network = g.force_bearing && !out.is_floating[g.i] && !out.is_floating[g.j];
  }
  // Cascade: they leave the count too, which may leave that end floating in turn.
  while (!pending.empty()) {
    const int b = pending.back();
    pending.pop_back();
    for (int r = row_start[b]; r < row_start[b + 1]; ++r) {
      GroupedContact& g = grouped[row_contacts[r]];
      if (!g.in_network) continue;
      g.in_network = g.counted = false;
      const int other = g.i == b ? g.j : g.i;
      if (other == b || !is_particle(bodies, other) || out.is_floating[other]) continue;
      if (--count[other] < min_contacts) {
        out.is_floating[other] = 1;
        pending.push_back(other);
      }
    }
  }

  int contact_ends = 0, max_count = 0;
  for (int b = 0; b < body_count; ++b) {
    if (!is_particle(bodies, b)) continue;
    if (out.is_floating[b]) {
      ++out.floating;
      continue;
    }
    contact_ends += count[b];
    max_count = std::max(max_count, count[b]);
  }
  for (const GroupedContact& g : grouped) {
    if (!g.in_network) continue;
    if (g.with_wall)
      ++out.wall_contacts;
    else
      ++out.particle_contacts;
  }
  const int connected = out.particles - out.floating;
  out.floating_fraction = ratio_or_zero(out.floating, out.particles);
  out.z = ratio_or_zero(contact_ends, connected);
  out.P_c.assign(connected > 0 ? max_count + 1 : 0, 0.0);
  for (int b = 0; b < body_count; ++b)
    if (is_particle(bodies, b) && !out.is_floating[b]) out.P_c[count[b]] += 1.0 / connected;
  return out;
}

// Partial connectivity z_gamma and P_gamma(c) of each contact type over the network.
void type_connectivity(const Bodies& bodies, const std::vector<GroupedContact>& grouped,
                       const Connectivity& connectivity, std::array<ContactTypeStatistics, 3>& types) {
  const int connected = connectivity.particles - connectivity.floating;
  if (connected == 0) return;
  for (int t = 0; t < 3; ++t) {
    std::vector<int> count(bodies.size(), 0);
    for (const GroupedContact& g : grouped) {
      if (!g.counted || type_index(g.type) != t) continue;
      if (is_particle(bodies, g.i)) ++count[g.i];
      if (is_particle(bodies, g.j)) ++count[g.j];
    }
    int ends = 0, max_count = 0;
    for (int b = 0; b < bodies.size(); ++b) {
      if (!is_particle(bodies, b) || connectivity.is_floating[b]) continue;
      ends += count[b];
      max_count = std::max(max_count, count[b]);
    }
    types[t].z = static_cast<double>(ends) / connected;
    types[t].P_c.assign(max_count + 1, 0.0);
    for (int b = 0; b < bodies.size(); ++b)
      if (is_particle(bodies, b) && !connectivity.is_floating[b]) types[t].P_c[count[b]] += 1.0 / connected;
  }
}

// One statistics contact in both local frames (section V).
struct FramedContact {
  ContactType type;
  Vector2d n, t, n_branch, t_branch;
  Vector2d branch;   // l = x_i - x_j
  Vector2d force;    // on i
  double l_n, l_t, length, f_n, f_t, f_n_branch, f_t_branch;
};

FramedContact framed(const Bodies& bodies, const GroupedContact& g) {
  FramedContact c;
  c.type = g.type;
  c.n = g.normal;
  c.t = perpendicular(g.normal);
  c.branch = Vector2d(bodies.x[g.i] - bodies.x[g.j], bodies.y[g.i] - bodies.y[g.j]);
  c.length = c.branch.norm();
  c.n_branch = c.length > 0.0 ? Vector2d(c.branch / c.length) : c.n;
  c.t_branch = perpendicular(c.n_branch);
  c.force = g.force;
  c.l_n = c.branch.dot(c.n);
  c.l_t = c.branch.dot(c.t);
  c.f_n = c.force.dot(c.n);
  c.f_t = c.force.dot(c.t);
  c.f_n_branch = c.force.dot(c.n_branch);
  c.f_t_branch = c.force.dot(c.t_branch);
  return c;
}

// Adds one contact to the un-normalised sums of eq. (Chi_tensors) in both frames.
void accumulate(const FramedContact& c, FabricTensors& contact_frame, FabricTensors& branch_frame) {
  const Matrix2d nn = c.n * c.n.transpose(), nt = c.n * c.t.transpose();
  contact_frame.fabric += nn;
  contact_frame.chi_ln += c.l_n * nn;
  contact_frame.chi_lt += c.l_t * nt;
  contact_frame.chi_fn += c.f_n * nn;
  contact_frame.chi_ft += c.f_t * nt;
  const Matrix2d nn_b = c.n_branch * c.n_branch.transpose(), nt_b = c.n_branch * c.t_branch.transpose();
  branch_frame.fabric += nn_b;
  branch_frame.chi_ln += c.length * nn_b;
  branch_frame.chi_fn += c.f_n_branch * nn_b;
  branch_frame.chi_ft += c.f_t_branch * nt_b;
}

void normalise(FabricTensors& sums, double count, double mean_length, double mean_force) {
  sums.fabric /= count;
  sums.chi_ln /= count * mean_length;
  sums.chi_lt /= count * mean_length;
  sums.chi_fn /= count * mean_force;
  sums.chi_ft /= count * mean_force;
}

void add_to(FabricTensors& total, const FabricTensors& part) {
  total.fabric += part.fabric;
  total.chi_ln += part.chi_ln;
  total.chi_lt += part.chi_lt;
  total.chi_fn += part.chi_fn;
  total.chi_ft += part.chi_ft;
}

// Eq. (Aniso_values) for the tensors `part` (a contact type, or the total itself),
// with the traces of the total tensors as denominators.
FrameAnisotropies anisotropies(const FabricTensors& part, const FabricTensors& total, const StressFrame& frame) {
  FrameAnisotropies a;
  a.a_c = ratio_or_zero(2.0 * frame.difference(part.fabric), total.fabric.trace());
  a.a_ln = ratio_or_zero(2.0 * frame.difference(part.chi_ln), total.chi_ln.trace()) - a.a_c;
  a.a_lt = ratio_or_zero(2.0 * frame.difference(part.chi_ln + part.chi_lt), (total.chi_ln + total.chi_lt).trace()) -
           a.a_c - a.a_ln;
  a.a_fn = ratio_or_zero(2.0 * frame.difference(part.chi_fn), total.chi_fn.trace()) - a.a_c;
  a.a_ft = ratio_or_zero(2.0 * frame.difference(part.chi_fn + part.chi_ft), (total.chi_fn + total.chi_ft).trace()) -
           a.a_c - a.a_fn;
  return a;
}

// Major principal direction of a symmetric 2x2 tensor, in [0, pi).
double major_direction(const Matrix2d& m) {
  return angle_modulo_pi(0.5 * std::atan2(m(0, 1) + m(1, 0), m(0, 0) - m(1, 1)));
}

// Weighted least squares y ~ a + b x, minimised by NLopt's L-BFGS in the centred
// variable x - <x>_w (a diagonal Hessian). Returns {a, b}; NaN with fewer than two points.
std::array<double, 2> fit_line(const std::vector<double>& x, const std::vector<double>& y,
                               const std::vector<double>& w) {
  if (x.size() < 2) return {nan, nan};
  struct Data {
    const std::vector<double>&x, &y, &w;
    double x_mean, weight_sum;
  };
  double weight_sum = 0.0, x_mean = 0.0, y_mean = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    weight_sum += w[k];
    x_mean += w[k] * x[k];
    y_mean += w[k] * y[k];
  }
  x_mean /= weight_sum;
  y_mean /= weight_sum;
  Data data{x, y, w, x_mean, weight_sum};
  // Mean weighted squared residual of ln(density) and its gradient in (a', b).
  auto objective = [](unsigned, const double* p, double* grad, void* raw) {
    const Data& d = *static_cast<const Data*>(raw);
    double value = 0.0, g0 = 0.0, g1 = 0.0;
    for (std::size_t k = 0; k < d.x.size(); ++k) {
      const double dx = d.x[k] - d.x_mean;
      const double residual = d.y[k] - p[0] - p[1] * dx;
      value += d.w[k] * residual * residual;
      g0 -= 2.0 * d.w[k] * residual;
      g1 -= 2.0 * d.w[k] * residual * dx;
    }
    if (grad) {
      grad[0] = g0 / d.weight_sum;
      grad[1] = g1 / d.weight_sum;
    }
    return value / d.weight_sum;
  };
  nlopt::opt optimiser(nlopt::LD_LBFGS, 2);
  optimiser.set_min_objective(objective, &data);
  optimiser.set_xtol_rel(1e-12);
  optimiser.set_ftol_abs(1e-16);
  optimiser.set_maxeval(1000);
  std::vector<double> p = {y_mean, 0.0};
  double value = 0.0;
  try {
    optimiser.optimize(p, value);
  } catch (const nlopt::roundoff_limited&) {
    // converged to rounding: p holds the best point found
  }
  return {p[0] - p[1] * x_mean, p[1]};
}

}  // namespace

std::vector<int> wall_bodies(const Bodies& bodies) {
  std::vector<int> walls;
  for (int b = 0; b < bodies.size(); ++b)
    if (bodies.shape[b] == ShapeKind::wall) walls.push_back(b);
  return walls;
}

BoxWalls box_walls(const Bodies& bodies) {
  std::vector<int> horizontal, vertical;
  for (int b : wall_bodies(bodies)) {
    const double angle = angle_modulo_pi(bodies.theta[b]);
    if (std::min(angle, pi - angle) < 1e-9)
      horizontal.push_back(b);
    else if (std::abs(angle - 0.5 * pi) < 1e-9)
      vertical.push_back(b);
    else
      throw std::invalid_argument("analysis: wall " + std::to_string(b) + " is neither horizontal nor vertical");
  }
  if (horizontal.size() != 2 || vertical.size() != 2)
    throw std::invalid_argument("analysis: a box needs two horizontal and two vertical walls");
  if (bodies.y[horizontal[0]] > bodies.y[horizontal[1]]) std::swap(horizontal[0], horizontal[1]);
  if (bodies.x[vertical[0]] > bodies.x[vertical[1]]) std::swap(vertical[0], vertical[1]);
  return {vertical[0], horizontal[0], vertical[1], horizontal[1]};
}

BoxGeometry box_inner_faces(const Bodies& bodies) {
  const BoxWalls w = box_walls(bodies);
  return {bodies.x[w.left] + bodies.radius[w.left], bodies.x[w.right] - bodies.radius[w.right],
          bodies.y[w.bottom] + bodies.radius[w.bottom], bodies.y[w.top] - bodies.radius[w.top]};
}

Strains strains(const BoxGeometry& box, const BoxGeometry& box0) {
  Strains s;
  s.eps_1 = -std::log(box.height() / box0.height());
  s.eps_2 = -std::log(box.width() / box0.width());
  s.eps_q = s.eps_1 - s.eps_2;
  s.eps_p = s.eps_1 + s.eps_2;
  return s;
}

StressState stress_state(const Matrix2d& sigma) {
  StressState s;
  s.tensor = sigma;
  s.p = 0.5 * (sigma(0, 0) + sigma(1, 1));
  s.q = std::hypot(0.5 * (sigma(0, 0) - sigma(1, 1)), 0.5 * (sigma(0, 1) + sigma(1, 0)));
  s.s1 = s.p + s.q;
  s.s2 = s.p - s.q;
  s.theta_sigma = major_direction(sigma);
  return s;
}

OrientationStatistics particle_orientations(const Bodies& bodies, double theta_sigma, int bins) {
  if (bins < 1) throw std::invalid_argument("analysis: orientation histograms need at least one bin");
  OrientationStatistics out;
  out.histogram.assign(bins, 0.0);
  double cos_sum = 0.0, sin_sum = 0.0, aligned_sum = 0.0;
  for (int b = 0; b < bodies.size(); ++b) {
    if (bodies.shape[b] != ShapeKind::rcr) continue;
    ++out.particles;
    const double angle = bodies.theta[b];
    out.histogram[angle_bin(angle, bins)] += 1.0;
    cos_sum += std::cos(2.0 * angle);
    sin_sum += std::sin(2.0 * angle);
    aligned_sum += std::cos(2.0 * (angle - theta_sigma));
  }
  if (out.particles == 0) return out;
  for (double& h : out.histogram) h /= out.particles;
  out.a_p = 2.0 * aligned_sum / out.particles;
  out.magnitude = 2.0 * std::hypot(cos_sum, sin_sum) / out.particles;
  out.theta_p = angle_modulo_pi(0.5 * std::atan2(sin_sum, cos_sum));
  return out;
}

PackingAnalysis analyze_packing(const Bodies& bodies, const Contacts& contacts, double time_step,
                                const BoxGeometry& box, const AnalysisOptions& options) {
  if (!(time_step > 0.0)) throw std::invalid_argument("analysis: time_step must be > 0");
  const double volume = box.area();
  if (!(box.width() > 0.0 && box.height() > 0.0)) throw std::invalid_argument("analysis: the box has no area");
  if (options.orientation_bins < 1) throw std::invalid_argument("analysis: orientation_bins must be >= 1");
  PackingAnalysis out;

  // Stress, eq. (M) and (sigma), from every point contact; partial stresses by type.
  Matrix2d moment_sum = Matrix2d::Zero();
  std::array<Matrix2d, 3> type_moment_sum = {Matrix2d::Zero(), Matrix2d::Zero(), Matrix2d::Zero()};
  for (int a = 0; a < contacts.size(); ++a) {
    const int i = contacts.body_i[a], j = contacts.body_j[a];
    const Vector2d normal(contacts.nx[a], contacts.ny[a]);
    const Vector2d force = (contacts.rn[a] * normal + contacts.rt[a] * perpendicular(normal)) / time_step;
    const Vector2d point(contacts.px[a], contacts.py[a]);
    Matrix2d moment = Matrix2d::Zero();
    if (is_particle(bodies, i)) moment -= force * (point - Vector2d(bodies.x[i], bodies.y[i])).transpose();
    if (is_particle(bodies, j)) moment += force * (point - Vector2d(bodies.x[j], bodies.y[j])).transpose();
    moment_sum += moment;
    type_moment_sum[type_index(contacts.type[a])] += moment;
  }
  out.stress = stress_state(symmetric_part(moment_sum) / volume);
  const StressFrame frame(out.stress.theta_sigma);
  const double p = out.stress.p;
  out.q_over_p = ratio_or_zero(out.stress.q, p);
  for (int t = 0; t < 3; ++t) {
    ContactTypeStatistics& type = out.types[t];
    type.stress = symmetric_part(type_moment_sum[t]) / volume;
    type.p_over_p = ratio_or_zero(0.5 * type.stress.trace(), p);
    type.q_over_p = ratio_or_zero(0.5 * frame.difference(type.stress), p);
  }

  // Solid fraction nu (section III).
  double particle_area = 0.0;
  for (int b = 0; b < bodies.size(); ++b)
    if (is_particle(bodies, b)) particle_area += shape_mass_properties(bodies.radius[b], bodies.half_length[b]).area;
  out.solid_fraction = particle_area / volume;

  // Contacts and connectivity (section IV.B).
  std::vector<GroupedContact> grouped = group_contacts(bodies, contacts, time_step);
  out.grouped_contacts = static_cast<int>(grouped.size());
  double normal_force_sum = 0.0;
  for (const GroupedContact& g : grouped) normal_force_sum += std::max(0.0, g.force.dot(g.normal));
  const double mean_normal_force = ratio_or_zero(normal_force_sum, grouped.size());
  {
    // The four definitions of ConnectivityDefinitions, each on its own copy of the flags.
    std::vector<GroupedContact> scratch;
    auto variant = [&](FloatingRemoval removal, double relative_threshold) {
      scratch = grouped;
      return connectivity_of(bodies, scratch, relative_threshold * mean_normal_force, options.min_contacts_non_floating,
                             removal);
    };
    out.definitions.paper = variant(FloatingRemoval::single_pass, 0.0);
    out.definitions.paper_threshold = variant(FloatingRemoval::single_pass, options.relative_force_threshold);
    out.definitions.cascade = variant(FloatingRemoval::cascade, 0.0);
    out.definitions.cascade_threshold = variant(FloatingRemoval::cascade, options.relative_force_threshold);
  }
  out.connectivity = connectivity_of(bodies, grouped, options.force_bearing_threshold * mean_normal_force,
                                     options.min_contacts_non_floating, options.floating_removal);
  for (const GroupedContact& g : grouped) out.force_bearing_contacts += g.force_bearing;
  type_connectivity(bodies, grouped, out.connectivity, out.types);

  // Particle orientations (section IV.A).
  out.orientations = particle_orientations(bodies, out.stress.theta_sigma, options.orientation_bins);

  // The statistics contacts in both frames (section V).
  std::vector<FramedContact> framed_contacts;
  for (const GroupedContact& g : grouped)
    if (g.in_network && !g.with_wall) framed_contacts.push_back(framed(bodies, g));
  const int count = static_cast<int>(framed_contacts.size());
  out.statistics_contacts = count;
  out.contact_orientations.assign(options.orientation_bins, 0.0);
  out.branch_orientations.assign(options.orientation_bins, 0.0);
  if (count == 0) return out;

  double length_sum = 0.0, f_n_sum = 0.0, f_t_abs_sum = 0.0, f_n_branch_sum = 0.0, f_t_branch_abs_sum = 0.0;
  for (const FramedContact& c : framed_contacts) {
    length_sum += c.length;
    f_n_sum += c.f_n;
    f_t_abs_sum += std::abs(c.f_t);
    f_n_branch_sum += c.f_n_branch;
    f_t_branch_abs_sum += std::abs(c.f_t_branch);
  }
  const double mean_length = length_sum / count;
  ForceSamples& forces = out.forces;
  forces.mean_normal = f_n_sum / count;
  forces.mean_abs_tangential = f_t_abs_sum / count;
  forces.mean_radial = f_n_branch_sum / count;
  forces.mean_abs_orthoradial = f_t_branch_abs_sum / count;

  // Fabric and force tensors (eq. Chi_tensors), total and by type (eq. Chi_tensors_cs_cc_ff).
  std::array<FabricTensors, 3> type_contact_tensors, type_branch_tensors;
  for (const FramedContact& c : framed_contacts)
    accumulate(c, type_contact_tensors[type_index(c.type)], type_branch_tensors[type_index(c.type)]);
  for (int t = 0; t < 3; ++t) {
    normalise(type_contact_tensors[t], count, mean_length, forces.mean_normal);
    normalise(type_branch_tensors[t], count, mean_length, forces.mean_radial);
    add_to(out.contact_tensors, type_contact_tensors[t]);
    add_to(out.branch_tensors, type_branch_tensors[t]);
  }
  out.contact_frame = anisotropies(out.contact_tensors, out.contact_tensors, frame);
  out.branch_frame = anisotropies(out.branch_tensors, out.branch_tensors, frame);
  out.theta_c = major_direction(out.contact_tensors.fabric);
  out.theta_c_branch = major_direction(out.branch_tensors.fabric);
  for (int t = 0; t < 3; ++t) {
    out.types[t].contact_frame = anisotropies(type_contact_tensors[t], out.contact_tensors, frame);
    out.types[t].branch_frame = anisotropies(type_branch_tensors[t], out.branch_tensors, frame);
  }

  // Per contact: orientations, sliding, force samples, weak/strong networks, types.
  NetworkSplit& networks = out.networks;
  int sliding = 0, weak = 0, weak_radial = 0;
  std::array<int, 3> type_count{}, type_weak{}, type_strong{};
  for (const FramedContact& c : framed_contacts) {
    out.contact_orientations[angle_bin(std::atan2(c.n.y(), c.n.x()), options.orientation_bins)] += 1.0 / count;
    out.branch_orientations[angle_bin(std::atan2(c.n_branch.y(), c.n_branch.x()), options.orientation_bins)] +=
        1.0 / count;
    sliding += std::abs(c.f_t) >= options.friction * c.f_n * (1.0 - options.sliding_tolerance);
    forces.normal.push_back(c.f_n / forces.mean_normal);
    forces.tangential.push_back(ratio_or_zero(std::abs(c.f_t), forces.mean_abs_tangential));
    forces.radial.push_back(c.f_n_branch / forces.mean_radial);
    forces.orthoradial.push_back(ratio_or_zero(std::abs(c.f_t_branch), forces.mean_abs_orthoradial));
    const Matrix2d stress = symmetric_part(c.force * c.branch.transpose()) / volume;
    const int t = type_index(c.type);
    ++type_count[t];
    weak_radial += c.f_n_branch < forces.mean_radial;
    if (c.f_n < forces.mean_normal) {
      ++weak;
      ++type_weak[t];
      networks.stress_weak += stress;
    } else {
      ++type_strong[t];
      networks.stress_strong += stress;
    }
  }
  out.sliding_fraction = static_cast<double>(sliding) / count;
  networks.weak_fraction = static_cast<double>(weak) / count;
  networks.weak_fraction_radial = static_cast<double>(weak_radial) / count;
  networks.p_weak_over_p = ratio_or_zero(0.5 * networks.stress_weak.trace(), p);
  networks.q_weak_over_p = ratio_or_zero(0.5 * frame.difference(networks.stress_weak), p);
  networks.p_strong_over_p = ratio_or_zero(0.5 * networks.stress_strong.trace(), p);
  networks.q_strong_over_p = ratio_or_zero(0.5 * frame.difference(networks.stress_strong), p);
  for (int t = 0; t < 3; ++t) {
    out.types[t].k = static_cast<double>(type_count[t]) / count;
    networks.types_weak[t] = ratio_or_zero(type_weak[t], weak);
    networks.types_strong[t] = ratio_or_zero(type_strong[t], count - weak);
  }
  return out;
}

PdfFit fit_force_pdf(const std::vector<double>& samples, const PdfFitOptions& options) {
  if (!(options.lowest_force > 0.0 && options.lowest_force < 1.0) || options.log_bins_below < 1 ||
      !(options.bin_width_above > 0.0))
    throw std::invalid_argument("fit_force_pdf: need 0 < lowest_force < 1, log_bins_below >= 1, bin_width_above > 0");
  PdfFit fit;
  const double total = static_cast<double>(samples.size());
  double largest = 1.0;
  for (double f : samples) largest = std::max(largest, f);
  const int bins_below = options.log_bins_below;
  const int bins_above = static_cast<int>((largest - 1.0) / options.bin_width_above) + 1;
  const double log_span = -std::log(options.lowest_force);  // ln(1 / lowest_force)
  std::vector<int> counts(bins_below + bins_above, 0);
  for (double f : samples) {
    if (f >= 1.0)
      ++counts[bins_below + std::min(bins_above - 1, static_cast<int>((f - 1.0) / options.bin_width_above))];
    else if (f >= options.lowest_force)
      ++counts[std::min(bins_below - 1, static_cast<int>(std::log(f / options.lowest_force) / log_span * bins_below))];
  }
  std::vector<double> x_below, y_below, w_below, x_above, y_above, w_above;
  for (int k = 0; k < bins_below + bins_above; ++k) {
    double lower, upper, centre;
    if (k < bins_below) {
      lower = options.lowest_force * std::exp(log_span * k / bins_below);
      upper = options.lowest_force * std::exp(log_span * (k + 1) / bins_below);
      centre = std::sqrt(lower * upper);
    } else {
      lower = 1.0 + (k - bins_below) * options.bin_width_above;
      upper = lower + options.bin_width_above;
      centre = 0.5 * (lower + upper);
    }
    const double density = total > 0.0 ? counts[k] / (total * (upper - lower)) : 0.0;
    fit.histogram.push_back({centre, density, counts[k]});
    if (counts[k] < std::max(1, options.min_count)) continue;
    if (k < bins_below) {
      x_below.push_back(std::log(centre));
      y_below.push_back(std::log(density));
      w_below.push_back(counts[k]);
    } else {
      x_above.push_back(centre);
      y_above.push_back(std::log(density));
      w_above.push_back(counts[k]);
    }
  }
  fit.bins_below = static_cast<int>(x_below.size());
  fit.bins_above = static_cast<int>(x_above.size());
  const std::array<double, 2> below = fit_line(x_below, y_below, w_below);  // ln P = ln P_below + beta ln f
  const std::array<double, 2> above = fit_line(x_above, y_above, w_above);  // ln P = c - alpha f
  fit.power_exponent = below[1];
  fit.density_below = std::exp(below[0]);
  fit.exponential_rate = -above[1];
  fit.density_above = std::exp(above[0] + above[1]);
  return fit;
}

double dilatancy_sin_psi(const std::vector<double>& eps_q, const std::vector<double>& eps_p, double eps_q_begin,
                         double eps_q_end) {
  if (eps_q.size() != eps_p.size()) throw std::invalid_argument("dilatancy_sin_psi: eps_q and eps_p differ in length");
  int n = 0;
  double x_mean = 0.0, y_mean = 0.0;
  for (std::size_t k = 0; k < eps_q.size(); ++k) {
    if (eps_q[k] < eps_q_begin || eps_q[k] > eps_q_end) continue;
    ++n;
    x_mean += eps_q[k];
    y_mean += eps_p[k];
  }
  if (n < 2) return nan;
  x_mean /= n;
  y_mean /= n;
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < eps_q.size(); ++k) {
    if (eps_q[k] < eps_q_begin || eps_q[k] > eps_q_end) continue;
    sxx += (eps_q[k] - x_mean) * (eps_q[k] - x_mean);
    sxy += (eps_q[k] - x_mean) * (eps_p[k] - y_mean);
  }
  return sxx > 0.0 ? -sxy / sxx : nan;
}

std::vector<double> dilatancy_sin_psi_series(const std::vector<double>& eps_q, const std::vector<double>& eps_p,
                                             double window_width) {
  std::vector<double> out(eps_q.size());
  for (std::size_t k = 0; k < eps_q.size(); ++k)
    out[k] = dilatancy_sin_psi(eps_q, eps_p, eps_q[k] - 0.5 * window_width, eps_q[k] + 0.5 * window_width);
  return out;
}

std::vector<int> residual_window(const std::vector<double>& eps_q, const std::vector<double>& q_over_p,
                                 const ResidualWindowOptions& options) {
  if (eps_q.size() != q_over_p.size()) throw std::invalid_argument("residual_window: eps_q and q/p differ in length");
  std::vector<int> window;
  if (eps_q.empty()) return window;
  int first = 0;
  double threshold = options.eps_q_min;
  if (options.rule == ResidualRule::after_peak) {
    if (!(options.fraction_after_peak > 0.0 && options.fraction_after_peak <= 1.0))
      throw std::invalid_argument("residual_window: fraction_after_peak must be in (0, 1]");
    first = static_cast<int>(std::max_element(q_over_p.begin(), q_over_p.end()) - q_over_p.begin());
    const double eps_last = *std::max_element(eps_q.begin(), eps_q.end());
    threshold = eps_q[first] + (1.0 - options.fraction_after_peak) * (eps_last - eps_q[first]);
  }
  for (int k = first; k < static_cast<int>(eps_q.size()); ++k)
    if (eps_q[k] >= threshold) window.push_back(k);
  return window;
}

SeriesStatistics series_statistics(const std::vector<double>& series, const std::vector<int>& indices) {
  SeriesStatistics s;
  s.samples = static_cast<int>(indices.size());
  if (indices.empty()) return {nan, nan, 0};
  for (int k : indices) s.mean += series[k];
  s.mean /= s.samples;
  for (int k : indices) s.std_dev += (series[k] - s.mean) * (series[k] - s.mean);
  s.std_dev = std::sqrt(s.std_dev / s.samples);
  return s;
}

}  // namespace nscd
