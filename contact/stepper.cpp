#include "contact/stepper.hpp"

#include "formulation/fclib.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace nscd {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool finite_all(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

// Mass of DOF k (0, 1: translation, 2: rotation) of body b.
double dof_mass(const Bodies& bodies, int b, int k) { return k < 2 ? bodies.mass[b] : bodies.inertia[b]; }
// The mass a free DOF has in the step: m + h theta c with its damping c (formulation.md §1,
// "a damped DOF"; m itself without damping).
double step_mass(const Bodies& bodies, int b, int k, double h, double theta) {
  return dof_mass(bodies, b, k) + h * theta * bodies.damping[b][k];
}

// Velocity of DOF k of body b.
double& dof_velocity(Bodies& bodies, int b, int k) {
  return k == 0 ? bodies.vx[b] : k == 1 ? bodies.vy[b] : bodies.omega[b];
}

// Position (or angle) of DOF k of body b.
double& dof_position(Bodies& bodies, int b, int k) {
  return k == 0 ? bodies.x[b] : k == 1 ? bodies.y[b] : bodies.theta[b];
}

std::string contacts_problem(const Contacts& c, int bodies) {
  const std::size_t n = c.body_i.size();
  if (c.body_j.size() != n || c.px.size() != n || c.py.size() != n || c.nx.size() != n || c.ny.size() != n ||
      c.gap.size() != n || c.type.size() != n || c.group.size() != n || c.key.size() != n || c.rn.size() != n ||
      c.rt.size() != n)
    return "contact arrays have different lengths";
  for (std::size_t a = 0; a < n; ++a) {
    const std::string name = "contact " + std::to_string(a) + ": ";
    if (c.body_i[a] < 0 || c.body_i[a] >= bodies || c.body_j[a] < 0 || c.body_j[a] >= bodies)
      return name + "body index out of range [0, " + std::to_string(bodies) + ")";
    if (c.body_i[a] == c.body_j[a]) return name + "both bodies are body " + std::to_string(c.body_i[a]);
    if (!std::isfinite(c.px[a]) || !std::isfinite(c.py[a]) || !std::isfinite(c.gap[a]) ||
        !std::isfinite(c.rn[a]) || !std::isfinite(c.rt[a]))
      return name + "a non-finite value";
    if (!(std::abs(std::hypot(c.nx[a], c.ny[a]) - 1.0) <= 1e-9)) return name + "the normal is not a unit vector";
    if (c.group[a] < 0 || c.group[a] >= static_cast<int>(n)) return name + "group index out of range";
  }
  return {};
}

}  // namespace

// ------------------------------------------------------------------ options

void FrictionTable::set(int a, int b, double value) {
  const int needed = std::max(a, b) + 1;
  if (needed > groups) {
    std::vector<double> larger(static_cast<std::size_t>(needed) * needed, 0.0);
    for (int i = 0; i < groups; ++i)
      for (int j = 0; j < groups; ++j) larger[static_cast<std::size_t>(i) * needed + j] = (*this)(i, j);
    mu = std::move(larger);
    groups = needed;
  }
  mu[static_cast<std::size_t>(a) * groups + b] = value;
  mu[static_cast<std::size_t>(b) * groups + a] = value;
}

std::string FrictionTable::validate() const {
  std::ostringstream msg;
  if (groups < 1)
    msg << "groups must be >= 1 (got " << groups << ")";
  else if (mu.size() != static_cast<std::size_t>(groups) * groups)
    msg << "mu has " << mu.size() << " entries, expected groups^2 = " << groups * groups;
  else
    for (int a = 0; a < groups && msg.tellp() == 0; ++a)
      for (int b = 0; b < groups; ++b) {
        const double value = (*this)(a, b);
        if (!std::isfinite(value) || value < 0.0) {
          msg << "mu(" << a << ", " << b << ") must be a finite number >= 0 (got " << value << ")";
          break;
        }
        if (value != (*this)(b, a)) {
          msg << "mu(" << a << ", " << b << ") = " << value << " differs from mu(" << b << ", " << a
              << ") = " << (*this)(b, a) << " (the table is symmetric)";
          break;
        }
      }
  return msg.str();
}

SolverOptions time_stepping_solver_options() {
  SolverOptions options;
  options.tolerance = 1e-6;
  options.record_history = false;
  options.check_every = 25;
  options.nsgs.anderson_memory = 0;
  options.nsgs.skip_after = 3;
  return options;
}

std::string StepOptions::validate() const {
  std::ostringstream msg;
  const SolverEntry* entry = find_solver(solver);
  if (!(time_step > 0.0) || !std::isfinite(time_step))
    msg << "time_step must be a finite number of seconds > 0 (got " << time_step << ")";
  else if (!(theta >= 0.5 && theta <= 1.0))
    msg << "theta must be in [0.5, 1] (got " << theta << ")";
  else if (!std::isfinite(gravity[0]) || !std::isfinite(gravity[1]))
    msg << "gravity must be finite (got " << gravity[0] << ", " << gravity[1] << ")";
  else if (!(detection.alert_distance >= 0.0) || !std::isfinite(detection.alert_distance))
    msg << "detection.alert_distance must be a finite distance >= 0 (got " << detection.alert_distance << ")";
  else if (!(detection.verlet_skin >= 0.0) || !std::isfinite(detection.verlet_skin))
    msg << "detection.verlet_skin must be a finite distance >= 0 (got " << detection.verlet_skin << ")";
  else if (!(overlap_correction >= 0.0 && overlap_correction <= 1.0))
    msg << "overlap_correction must be in [0, 1] (got " << overlap_correction << ")";
  else if (overlap_removal == OverlapRemoval::projection && gap_term != GapTerm::positive)
    msg << "overlap_removal = projection needs the positive gap term (the signed one removes overlaps itself)";
  else if (!(alert_velocity_factor >= 0.0) || !std::isfinite(alert_velocity_factor))
    msg << "alert_velocity_factor must be a finite number >= 0 (got " << alert_velocity_factor << ")";
  else if (!(detection.parallel_tolerance >= 0.0 && detection.parallel_tolerance < 1.5707963267948966))
    msg << "detection.parallel_tolerance must be in [0, pi/2) rad (got " << detection.parallel_tolerance << ")";
  else if (entry == nullptr)
    msg << "solver: unknown backend '" << solver << "' (known: " << solver_names() << ")";
  else if (!entry->supports_2d)
    msg << "solver: " << solver << " does not take 2D problems";
  else if (!fallback_solver.empty() && find_solver(fallback_solver) == nullptr)
    msg << "fallback_solver: unknown backend '" << fallback_solver << "' (known: " << solver_names() << ")";
  else if (threads < 0)
    msg << "threads must be >= 0 (0: OMP_NUM_THREADS if set, else 1; got " << threads << ")";
  else if (fallback_max_iterations < 1)
    msg << "fallback_max_iterations must be >= 1 (got " << fallback_max_iterations << ")";
  else if (fallback_try_iterations < 1)
    msg << "fallback_try_iterations must be >= 1 (got " << fallback_try_iterations << ")";
  else if (fallback_after < 0)
    msg << "fallback_after must be >= 0 iterations (0: the fallback only at solver_options.max_iterations; got "
        << fallback_after << ")";
  else if (const std::string s = solver_options.validate(); !s.empty())
    msg << "solver_options: " << s;
  else if (const std::string f = friction.validate(); !f.empty())
    msg << "friction: " << f;
  return msg.str();
}

void StepHistory::append(const StepReport& report) {
  iterations.push_back(report.iterations());
  error.push_back(report.solver.error);
  seconds.push_back(report.seconds());
  solve_seconds.push_back(report.solve_seconds);
  contacts.push_back(report.contacts);
  status.push_back(report.solver.status);
}

std::string check_scene(const Bodies& b, const StepOptions& options) {
  const std::size_t n = b.x.size();
  if (b.y.size() != n || b.theta.size() != n || b.vx.size() != n || b.vy.size() != n || b.omega.size() != n ||
      b.shape.size() != n || b.radius.size() != n || b.half_length.size() != n || b.mass.size() != n ||
      b.inertia.size() != n || b.material.size() != n || b.control.size() != n || b.dof_value.size() != n ||
      b.damping.size() != n)
    return "body arrays have different lengths";
  if (!finite_all(b.x) || !finite_all(b.y) || !finite_all(b.theta) || !finite_all(b.vx) || !finite_all(b.vy) ||
      !finite_all(b.omega) || !finite_all(b.radius) || !finite_all(b.half_length) || !finite_all(b.mass) ||
      !finite_all(b.inertia))
    return "a body has a non-finite position, velocity, size or mass";
  for (std::size_t k = 0; k < n; ++k) {
    const std::string name = "body " + std::to_string(k) + ": ";
    const bool wall = b.shape[k] == ShapeKind::wall;
    if (wall ? !(b.radius[k] >= 0.0) : !(b.radius[k] > 0.0))
      return name + "radius " + std::to_string(b.radius[k]) + (wall ? " must be >= 0" : " must be > 0");
    if (!(b.half_length[k] >= 0.0)) return name + "half_length must be >= 0";
    for (int d = 0; d < 3; ++d) {
      if (!std::isfinite(b.dof_value[k][d])) return name + "non-finite DOF value";
      if (!(b.damping[k][d] >= 0.0) || !std::isfinite(b.damping[k][d]))
        return name + "damping must be finite and >= 0";
      if (b.control[k][d] == DofControl::free && !(dof_mass(b, static_cast<int>(k), d) > 0.0))
        return name + (d < 2 ? "mass" : "inertia") + " must be > 0 for a free DOF";
    }
    if (b.material[k] < 0 || b.material[k] >= options.friction.groups)
      return name + "material " + std::to_string(b.material[k]) + " is not in the friction table (groups 0.." +
             std::to_string(options.friction.groups - 1) + ")";
  }
  return {};
}

void contact_forces(const Bodies& bodies, const Contacts& contacts, double time_step, BodyForces& out) {
  const int nb = bodies.size();
  out.fx.assign(nb, 0.0);
  out.fy.assign(nb, 0.0);
  out.moment.assign(nb, 0.0);
  // On i: +(r_N n + r_T t) / h at the contact point, on j the opposite (§1).
  for (int a = 0; a < contacts.size(); ++a) {
    const double nx = contacts.nx[a], ny = contacts.ny[a];
    const double fx = (contacts.rn[a] * nx - contacts.rt[a] * ny) / time_step;
    const double fy = (contacts.rn[a] * ny + contacts.rt[a] * nx) / time_step;
    const int i = contacts.body_i[a], j = contacts.body_j[a];
    out.fx[i] += fx;
    out.fy[i] += fy;
    out.moment[i] += (contacts.px[a] - bodies.x[i]) * fy - (contacts.py[a] - bodies.y[i]) * fx;
    out.fx[j] -= fx;
    out.fy[j] -= fy;
    out.moment[j] -= (contacts.px[a] - bodies.x[j]) * fy - (contacts.py[a] - bodies.y[j]) * fx;
  }
}

// --------------------------------------------------------------- simulation

Simulation::Simulation(Bodies bodies, StepOptions options)
    : Simulation(std::move(bodies), std::move(options), Contacts{}, 0.0, 0, StepHistory{}) {}

Simulation::Simulation(Bodies bodies, StepOptions options, Contacts contacts, double time, long long step,
                       StepHistory history)
    : bodies_(std::move(bodies)),
      contacts_(std::move(contacts)),
      options_(std::move(options)),
      time_(time),
      step_(step),
      history_(std::move(history)) {
  if (const std::string why = options_.validate(); !why.empty())
    throw std::invalid_argument("step options: " + why);
  if (const std::string why = check_scene(bodies_, options_); !why.empty())
    throw std::invalid_argument("scene: " + why);
  if (const std::string why = contacts_problem(contacts_, bodies_.size()); !why.empty())
    throw std::invalid_argument("contacts: " + why);
  if (!std::isfinite(time_) || step_ < 0)
    throw std::invalid_argument("clock: time must be finite and the step index >= 0");
  choose_solver();
}

Simulation::Simulation(Simulation&&) noexcept = default;
Simulation& Simulation::operator=(Simulation&&) noexcept = default;
Simulation::~Simulation() = default;

void Simulation::set_options(const StepOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw std::invalid_argument("step options: " + why);
  if (const std::string why = check_scene(bodies_, options); !why.empty())
    throw std::invalid_argument("scene: " + why);
  options_ = options;
  choose_solver();
}

// Factors only (W not assembled: the first backend sweeps on the factors and does not read
// W): a fallback that needs W gets it assembled here, once per step.
void Simulation::assemble_for_fallback() {
  if (problem_.W.size() == 0 && !fallback_entry_->uses_factors) local_problem();
}

// The hybrid policy (StepOptions::fallback_solver): the second backend from the first
// one's iterate (solution_) when that one stopped above the tolerance; the lower error
// wins. Nothing when there is no fallback or it does not take the problem.
void Simulation::run_fallback(StepReport& report, int d, int nc) {
  if (fallback_ == nullptr || report.solver.converged() || report.solver.status == SolverStatus::invalid_input ||
      !unsupported_reason(*fallback_entry_, d, nc).empty())
    return;
  assemble_for_fallback();
  const bool usable = solution_.r.size() == d * nc && solution_.r.allFinite();
  // From the first backend's iterate (the step's own warm start stays for dump_step).
  const SolverReport second = usable ? fallback_->solve(problem_, fallback_options_, solution_.r, fallback_solution_)
                                     : fallback_->solve(problem_, fallback_options_, fallback_solution_);
  if (!report.fallback) report.first_error = report.solver.error;
  report.fallback = true;
  report.fallback_iterations += second.iterations;
  if (fallback_solution_.r.size() == d * nc && fallback_solution_.r.allFinite() &&
      (!usable || second.error < report.solver.error)) {
    std::swap(solution_, fallback_solution_);
    report.solver = second;
    report.solver.message += " (fallback after " + std::to_string(report.first_iterations) + " iterations of " +
                             entry_->name + ")";
  }
}

// One of the fallback's tries during the first backend's solve (SolverOptions::on_evaluation,
// StepOptions::fallback_after): from the first backend's iterate r, at the first evaluation
// at or past probe_.next. Returns true (stop the first backend) when the try converged.
bool Simulation::try_fallback(int iteration, double error, const Vector& r) {
  if (iteration < probe_.next) return false;
  const int every = options_.fallback_after;
  probe_.next = (iteration / every + 1) * every;
  StepReport& report = *probe_.report;
  assemble_for_fallback();
  const SolverReport second = fallback_->solve(problem_, try_options_, r, fallback_solution_);
  if (!report.fallback) report.first_error = error;
  report.fallback = true;
  report.fallback_iterations += second.iterations;
  if (!second.converged() || fallback_solution_.r.size() != r.size() || !fallback_solution_.r.allFinite())
    return false;
  probe_.solved = true;
  probe_.solved_report = second;
  probe_.solved_report.message += " (fallback after " + std::to_string(iteration) + " iterations of " + entry_->name + ")";
  return true;
}

// The step's solve: `solver` first, with the fallback tried from its iterate every
// StepOptions::fallback_after iterations while it runs (try_fallback), and once more where
// it ends above the tolerance (run_fallback).
void Simulation::solve_step(StepReport& report, int d, int nc) {
  const bool probing = fallback_ != nullptr && options_.fallback_after > 0 &&
                       options_.fallback_after < solve_options_.max_iterations &&
                       unsupported_reason(*fallback_entry_, d, nc).empty();
  probe_ = Probe{};
  if (probing) {
    probe_.report = &report;
    probe_.next = options_.fallback_after;
    first_options_.on_evaluation = [this](int iteration, double error, const Vector& r) {
      return try_fallback(iteration, error, r);
    };
  }
  {
    // No pointer to this simulation is left in the options after the solve (a moved
    // simulation would dangle), whatever way the solve ends.
    struct Clear {
      SolverOptions& o;
      ~Clear() { o.on_evaluation = nullptr; }
    } clear{first_options_};
    report.solver = solver_->solve(problem_, first_options_, warm_start_, solution_);
  }
  report.first_iterations = report.solver.iterations;
  if (probe_.solved) {
    std::swap(solution_, fallback_solution_);
    report.solver = probe_.solved_report;
    return;
  }
  run_fallback(report, d, nc);  // `solver` ended above the tolerance: the last try
}

void Simulation::choose_solver() {
  entry_ = find_solver(options_.solver);
  solver_ = entry_->make();
  fallback_entry_ = options_.fallback_solver.empty() ? nullptr : find_solver(options_.fallback_solver);
  fallback_ = fallback_entry_ != nullptr ? fallback_entry_->make() : nullptr;
  solve_options_ = options_.solver_options;
  solve_options_.threads = options_.threads;
  fallback_options_ = solve_options_;
  fallback_options_.max_iterations = options_.fallback_max_iterations;
  try_options_ = solve_options_;
  try_options_.max_iterations = options_.fallback_try_iterations;
  first_options_ = solve_options_;
}

StepReport Simulation::step() {
  const auto start = Clock::now();
  remember_impulses();
  DetectionOptions detection = options_.detection;
  if (options_.alert_velocity_factor > 0.0) {
    double v_max = 0.0;
    for (int b = 0; b < bodies_.size(); ++b)
      v_max = std::max(v_max, std::hypot(bodies_.vx[b], bodies_.vy[b]) +
                                  std::abs(bodies_.omega[b]) * (bodies_.half_length[b] + bodies_.radius[b]));
    detection.alert_distance = std::max(detection.alert_distance, options_.alert_velocity_factor * options_.time_step * v_max);
  }
  detector_.detect(bodies_, detection, contacts_, options_.threads);
  recall_impulses();
  const double detection_seconds = seconds_since(start);
  StepReport report = advance();
  report.detection_seconds = detection_seconds;
  history_.append(report);
  return report;
}

StepReport Simulation::step_with_contacts() {
  if (const std::string why = contacts_problem(contacts_, bodies_.size()); !why.empty())
    throw std::invalid_argument("contacts: " + why);
  StepReport report = advance();
  history_.append(report);
  return report;
}

// Warm start table: (key, r_N, r_T) of the contacts of the step just done, by key.
void Simulation::remember_impulses() {
  const int nc = contacts_.size();
  previous_.resize(nc);
  for (int a = 0; a < nc; ++a) previous_[a] = {contacts_.key[a], contacts_.rn[a], contacts_.rt[a]};
  const auto by_key = [](const KeyedImpulse& l, const KeyedImpulse& r) { return l.key < r.key; };
  if (!std::is_sorted(previous_.begin(), previous_.end(), by_key))
    std::sort(previous_.begin(), previous_.end(), by_key);
}

// The new contacts take the impulses of the previous contacts of the same key (0 if
// none). The detector lists contacts by key, so the cursor only moves forward (O(nc));
// a key out of order restarts it by binary search.
// A body pair whose points changed features (a side-side pair turning into cap-on-side
// points as the cores' angle passes the parallel tolerance, a cap sliding off a side)
// would lose its load: the impulses of the pair's previous points whose keys are gone
// are shared evenly among its new points without a key of their own.
void Simulation::recall_impulses() {
  const int nc = contacts_.size();
  const std::size_t count = previous_.size();
  const auto first_at_least = [&](std::uint64_t k) {
    return static_cast<std::size_t>(std::lower_bound(previous_.begin(), previous_.end(), k,
                                                     [](const KeyedImpulse& e, std::uint64_t x) { return e.key < x; }) -
                                    previous_.begin());
  };
  std::size_t cursor = 0;
  for (int a = 0; a < nc;) {
    // The points of one body pair: contacts a .. end - 1 (keys differ only in the feature).
    const std::uint64_t pair = contacts_.key[a] >> 16;
    int end = a + 1;
    while (end < nc && (contacts_.key[end] >> 16) == pair) ++end;
    int unmatched = 0;
    for (int b = a; b < end; ++b) {
      const std::uint64_t key = contacts_.key[b];
      if (b > 0 && key < contacts_.key[b - 1]) cursor = first_at_least(key);
      while (cursor < count && previous_[cursor].key < key) ++cursor;
      const bool found = cursor < count && previous_[cursor].key == key;
      if (!found) {
        contacts_.rn[b] = contacts_.rt[b] = std::numeric_limits<double>::quiet_NaN();  // set below
        ++unmatched;
        continue;
      }
      contacts_.rn[b] = previous_[cursor].rn;
      contacts_.rt[b] = previous_[cursor].rt;
    }
    if (unmatched == 0) {
      a = end;
      continue;
    }
    // The previous points of the pair whose keys no new point has (exact: a structural
    // test, no difference of sums that round-off could push across zero).
    double lost_n = 0.0, lost_t = 0.0;
    for (std::size_t e = first_at_least(pair << 16); e < count && (previous_[e].key >> 16) == pair; ++e) {
      bool kept = false;
      for (int b = a; b < end && !kept; ++b) kept = contacts_.key[b] == previous_[e].key;
      if (kept) continue;
      lost_n += previous_[e].rn;
      lost_t += previous_[e].rt;
    }
    const double share_n = lost_n > 0.0 ? lost_n / unmatched : 0.0;
    const double share_t = lost_n > 0.0 ? lost_t / unmatched : 0.0;
    for (int b = a; b < end; ++b)
      if (std::isnan(contacts_.rn[b])) {
        contacts_.rn[b] = share_n;
        contacts_.rt[b] = share_t;
      }
    a = end;
  }
}

// Unknowns: the free DOFs, in body order (so each column of H has sorted rows),
// less the rotations when they are dropped.
void Simulation::select_unknowns(bool drop_rotations) {
  const int nb = bodies_.size();
  unknown_of_.resize(3 * static_cast<std::size_t>(nb));
  int n = 0;
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k) {
      const bool unknown = bodies_.control[b][k] == DofControl::free && !(k == 2 && drop_rotations);
      unknown_of_[3 * b + k] = unknown ? n++ : -1;
    }
  unknowns_ = n;
}

// M = diag(m, m, I) over the unknowns (§1), each plus h theta c where the DOF is damped;
// factorised again only when it changed.
void Simulation::build_mass_matrix() {
  const int n = unknowns_;
  bool same = mass_current_ && M_.rows() == n;
  if (M_.rows() != n) {
    M_.resize(n, n);
    M_.resizeNonZeros(n);
    for (int i = 0; i < n; ++i) {
      M_.outerIndexPtr()[i] = i;
      M_.innerIndexPtr()[i] = i;
    }
    M_.outerIndexPtr()[n] = n;
  }
  inverse_mass_.resize(n);
  double* mass = M_.valuePtr();
  const int nb = bodies_.size();
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k) {
      const int i = unknown_of_[3 * b + k];
      if (i < 0) continue;
      const double m = step_mass(bodies_, b, k, options_.time_step, options_.theta);
      if (mass[i] != m) {
        mass[i] = m;
        same = false;
      }
      inverse_mass_[i] = 1.0 / m;
    }
  if (!same) mass_current_ = assembler_.factorize(M_);
}

// v_free = v- + h M^-1 F with F = m g + the external force on the DOF (§1); a DOF with
// an imposed velocity has it over the whole step (v- = v+ = the imposed value). A damped
// DOF (damping c): v_free = v- + h (F - c v-) / (m + h theta c) (§1, "a damped DOF").
void Simulation::compute_free_velocity() {
  const int nb = bodies_.size();
  const double h = options_.time_step;
  v_free_.resize(3 * static_cast<std::size_t>(nb));
  v_start_.resize(3 * static_cast<std::size_t>(nb));
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k) {
      double& v = dof_velocity(bodies_, b, k);
      const double value = bodies_.dof_value[b][k];
      if (bodies_.control[b][k] == DofControl::velocity) {
        v = value;
        v_free_[3 * b + k] = value;
      } else {
        const double c = bodies_.damping[b][k];
        double acceleration;
        if (c == 0.0) {  // undamped: the formula as it was, the same bits
          acceleration = value / dof_mass(bodies_, b, k);
          if (options_.gravity_on && k < 2) acceleration += options_.gravity[k];
        } else {
          const double m = dof_mass(bodies_, b, k);
          double force = value - c * v;
          if (options_.gravity_on && k < 2) force += m * options_.gravity[k];
          acceleration = force / step_mass(bodies_, b, k, h, options_.theta);
        }
        v_free_[3 * b + k] = v + h * acceleration;
      }
      v_start_[3 * b + k] = v;
    }
}

// H (unknowns x d nc), column d a + c for component c of contact a (§1):
//   H_a^T v = [n t]^T (v_i + omega_i k x (c - x_i) - v_j - omega_j k x (c - x_j)),
// rows (x, y, theta) of body i: (e_x, e_y, (c - x_i) x e) for e = n or t, body j's
// negated. Known DOFs (imposed or dropped) go into w with their velocity, and
// w_N += g+ / (h theta) (§1, the gap term; g+ = max(g, 0) or g, see GapTerm). f = M v_free.
void Simulation::build_contact_operator(int d) {
  const int nc = contacts_.size();
  const int columns = d * nc;
  const double gap_rate = 1.0 / (options_.time_step * options_.theta);
  const bool signed_gap = options_.gap_term == GapTerm::signed_gap;
  // The velocity term's push-out; with OverlapRemoval::projection, none (positions are
  // corrected after the step instead, project_overlaps()).
  const double push_out = options_.overlap_removal == OverlapRemoval::velocity ? options_.overlap_correction : 0.0;
  if (H_.rows() != unknowns_ || H_.cols() != columns) H_.resize(unknowns_, columns);
  H_.resizeNonZeros(6 * static_cast<Eigen::Index>(columns));
  int* outer = H_.outerIndexPtr();
  int* inner = H_.innerIndexPtr();
  double* values = H_.valuePtr();
  w_.resize(columns);

  int nnz = 0;
  outer[0] = 0;
  for (int a = 0; a < nc; ++a) {
    const int i = contacts_.body_i[a], j = contacts_.body_j[a];
    const double nx = contacts_.nx[a], ny = contacts_.ny[a];
    const double arm[2][2] = {{contacts_.px[a] - bodies_.x[i], contacts_.py[a] - bodies_.y[i]},
                              {contacts_.px[a] - bodies_.x[j], contacts_.py[a] - bodies_.y[j]}};
    const int body[2] = {i, j};
    const double sign[2] = {1.0, -1.0};
    const int first = i < j ? 0 : 1;  // lower body first: sorted rows
    for (int c = 0; c < d; ++c) {
      const double ex = c == 0 ? nx : -ny, ey = c == 0 ? ny : nx;
      // positive law: an overlap is only kept from growing, or removed by the fraction
      // overlap_correction per step (a small Baumgarte term); signed: removed in one step.
      const double g = contacts_.gap[a];
      const double gap = signed_gap ? g : std::max(g, 0.0) + push_out * std::min(g, 0.0);
      double known = c == 0 ? gap * gap_rate : 0.0;
      for (int s = first, e = 0; e < 2; ++e, s = 1 - s) {
        const int b = body[s];
        const double entry[3] = {sign[s] * ex, sign[s] * ey, sign[s] * (arm[s][0] * ey - arm[s][1] * ex)};
        for (int k = 0; k < 3; ++k) {
          const int row = unknown_of_[3 * b + k];
          if (row < 0) {
            known += entry[k] * v_free_[3 * b + k];
            continue;
          }
          inner[nnz] = row;
          values[nnz] = entry[k];
          ++nnz;
        }
      }
      w_[d * a + c] = known;
      outer[d * a + c + 1] = nnz;
    }
  }
  H_.resizeNonZeros(nnz);

  f_.resize(unknowns_);
  const int nb = bodies_.size();
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k)
      if (const int row = unknown_of_[3 * b + k]; row >= 0)
        f_[row] = step_mass(bodies_, b, k, options_.time_step, options_.theta) * v_free_[3 * b + k];
}

// v+ = v_free + M^-1 H r on the unknowns, v_free elsewhere; x+ = x- + h ((1 - theta) v- + theta v+) (§1).
void Simulation::update_state(const Vector& r, int d) {
  const int nc = contacts_.size();
  generalised_impulse_.assign(unknowns_, 0.0);
  const int* outer = H_.outerIndexPtr();
  const int* inner = H_.innerIndexPtr();
  const double* values = H_.valuePtr();
  for (int col = 0; col < d * nc; ++col)
    for (int p = outer[col]; p < outer[col + 1]; ++p) generalised_impulse_[inner[p]] += values[p] * r[col];

  const double h = options_.time_step, theta = options_.theta;
  const int nb = bodies_.size();
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k) {
      const int dof = 3 * b + k, row = unknown_of_[dof];
      const double v_end = row >= 0 ? v_free_[dof] + inverse_mass_[row] * generalised_impulse_[row] : v_free_[dof];
      dof_position(bodies_, b, k) += h * ((1.0 - theta) * v_start_[dof] + theta * v_end);
      dof_velocity(bodies_, b, k) = v_end;
    }
  for (int a = 0; a < nc; ++a) {
    contacts_.rn[a] = r[d * a];
    contacts_.rt[a] = d == 2 ? r[d * a + 1] : 0.0;
  }
}

// OverlapRemoval::projection (stepper.hpp), after update_state(): the predicted gap of
// contact a over the step, linearised, is
//   g+_a = g_a + h (H_N,a^T v_theta + k_a),   v_theta = (1 - theta) v- + theta v+ (§1),
// k_a the imposed DOFs' part of w_N (w_N minus its gap term). The frictionless problem
//   W_N lambda + q >= 0 _|_ lambda >= 0,  W_N = H_N^T M^-1 H_N,  q = max(g+, 0) + c min(g+, 0)
// (c = overlap_correction) asks each predicted overlap to shrink by the fraction c, and
// keeps open gaps from closing; the positions of the unknowns then move by
// dx = M^-1 H_N lambda. H_N: the normal columns of H_ (its columns d a).
void Simulation::project_overlaps(int d, StepReport& report) {
  const int nc = contacts_.size();
  const double h = options_.time_step, theta = options_.theta;
  const double gap_rate = 1.0 / (h * theta);
  const double c = options_.overlap_correction;
  v_theta_.assign(unknowns_, 0.0);
  const int nb = bodies_.size();
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k)
      if (const int row = unknown_of_[3 * b + k]; row >= 0)
        v_theta_[row] = (1.0 - theta) * v_start_[3 * b + k] + theta * dof_velocity(bodies_, b, k);

  const int* outer = H_.outerIndexPtr();
  const int* inner = H_.innerIndexPtr();
  const double* values = H_.valuePtr();
  projection_w_.resize(nc);
  int overlaps = 0;
  for (int a = 0; a < nc; ++a) {
    const int col = d * a;
    double un = 0.0;
    for (int p = outer[col]; p < outer[col + 1]; ++p) un += values[p] * v_theta_[inner[p]];
    const double g = contacts_.gap[a];
    const double imposed = w_[col] - std::max(g, 0.0) * gap_rate;
    const double predicted = g + h * (un + imposed);
    if (predicted < 0.0) ++overlaps;
    projection_w_[a] = std::max(predicted, 0.0) + c * std::min(predicted, 0.0);
  }
  report.projected_overlaps = overlaps;
  report.projection_status = SolverStatus::converged;
  if (overlaps == 0) return;

  // H_N and the normal-only problem (d = 1, mu = 0), through the step's assembler.
  if (d == 1) {
    H_normal_ = H_;
  } else {
    H_normal_.resize(unknowns_, nc);
    H_normal_.resizeNonZeros(H_.nonZeros());
    int* outer_n = H_normal_.outerIndexPtr();
    int* inner_n = H_normal_.innerIndexPtr();
    double* values_n = H_normal_.valuePtr();
    int nnz = 0;
    outer_n[0] = 0;
    for (int a = 0; a < nc; ++a) {
      for (int p = outer[d * a]; p < outer[d * a + 1]; ++p) {
        inner_n[nnz] = inner[p];
        values_n[nnz] = values[p];
        ++nnz;
      }
      outer_n[a + 1] = nnz;
    }
    H_normal_.resizeNonZeros(nnz);
  }
  const bool own_solver = entry_->supports_1d;
  const SolverEntry* entry = own_solver ? entry_ : find_solver("nsgs");
  if (!own_solver && !projection_solver_) projection_solver_ = entry->make();
  Solver& solver = own_solver ? *solver_ : *projection_solver_;
  projection_problem_.dimension = 1;
  if (projection_problem_.mu.size() != nc) projection_problem_.mu = Vector::Zero(nc);  // mu = 0, kept between steps
  if (zero_force_.size() != unknowns_) zero_force_ = Vector::Zero(unknowns_);
  const bool factored = entry->reads_factors_with(solve_options_);
  bool assembled = factored ? assembler_.assemble_free_velocity(H_normal_, zero_force_, projection_w_, projection_problem_.q)
                            : assembler_.assemble(H_normal_, zero_force_, projection_w_, projection_problem_.W,
                                                  projection_problem_.q);
  if (factored) {
    projection_problem_.W.resize(0, 0);
    assembled = assembled && assembler_.factor(H_normal_, projection_problem_.factors);
  } else {
    projection_problem_.factors = DelassusFactors{};
  }
  if (!assembled) {
    report.projection_status = SolverStatus::linear_solve_failed;
    return;
  }
  // The step's solver options (its threads among them); lambda from 0: the overlaps left are small.
  const SolverReport solved = solver.solve(projection_problem_, solve_options_, projection_solution_);
  report.projection_status = solved.status;
  const Vector& lambda = projection_solution_.r;
  if (lambda.size() != nc || !lambda.allFinite()) return;

  generalised_impulse_.assign(unknowns_, 0.0);
  const int* outer_n = H_normal_.outerIndexPtr();
  const int* inner_n = H_normal_.innerIndexPtr();
  const double* values_n = H_normal_.valuePtr();
  for (int a = 0; a < nc; ++a)
    for (int p = outer_n[a]; p < outer_n[a + 1]; ++p) generalised_impulse_[inner_n[p]] += values_n[p] * lambda[a];
  for (int b = 0; b < nb; ++b)
    for (int k = 0; k < 3; ++k)
      if (const int row = unknown_of_[3 * b + k]; row >= 0)
        dof_position(bodies_, b, k) += inverse_mass_[row] * generalised_impulse_[row];
}

StepReport Simulation::advance() {
  auto start = Clock::now();
  StepReport report;
  const int nc = contacts_.size();

  // The scene's shortcuts (file comment): frictionless, and only disks turning.
  contact_mu_.resize(nc);
  bool frictionless = true;
  for (int a = 0; a < nc; ++a) {
    contact_mu_[a] = options_.friction(bodies_.material[contacts_.body_i[a]], bodies_.material[contacts_.body_j[a]]);
    frictionless = frictionless && contact_mu_[a] == 0.0;
  }
  bool only_disks_turn = true;
  for (int b = 0; b < bodies_.size() && only_disks_turn; ++b)
    only_disks_turn = bodies_.control[b][2] != DofControl::free || bodies_.shape[b] == ShapeKind::disk;
  const bool shortcut = options_.shortcuts && frictionless;
  const int d = shortcut && entry_->supports_1d ? 1 : 2;
  select_unknowns(shortcut && only_disks_turn);
  build_mass_matrix();
  compute_free_velocity();

  report.contacts = nc;
  report.dimension = d;
  report.unknowns = unknowns_;
  problem_.dimension = d;
  problem_.mu = Eigen::Map<const Vector>(contact_mu_.data(), nc);
  report.solver.solver = options_.solver;
  if (nc == 0) {
    problem_.W.resize(0, 0);
    problem_.factors = DelassusFactors{};
    delassus_pending_ = false;
    problem_.q.resize(0);
    solution_.r.resize(0);
    solution_.u.resize(0);
    report.solver.status = SolverStatus::converged;
    report.solver.message = "no contacts";
    report.assembly_seconds = seconds_since(start);
  } else {
    build_contact_operator(d);
    // A backend that sweeps on the factors W = H^T M^-1 H (nsgs) gets them, and W only
    // when StepOptions::assemble_delassus (else local_problem() assembles it on demand).
    const bool factored = entry_->reads_factors_with(solve_options_);
    const bool skip_w = factored && !options_.assemble_delassus;
    bool assembled = mass_current_;
    if (assembled && skip_w) {
      problem_.W.resize(0, 0);
      assembled = assembler_.assemble_free_velocity(H_, f_, w_, problem_.q);
    } else if (assembled) {
      assembled = assembler_.assemble(H_, f_, w_, problem_.W, problem_.q);
    }
    if (assembled && factored)
      assembled = assembler_.factor(H_, problem_.factors);
    else
      problem_.factors = DelassusFactors{};
    delassus_pending_ = assembled && skip_w;
    report.assembly_seconds = seconds_since(start);
    start = Clock::now();
    if (!assembled) {
      report.solver.status = SolverStatus::linear_solve_failed;
      report.solver.message = "Delassus assembly failed: " + assembler_.message();
      solution_.r = Vector::Zero(d * nc);
      solution_.u = Vector::Zero(d * nc);
    } else {
      warm_start_.resize(d * nc);
      for (int a = 0; a < nc; ++a) {
        warm_start_[d * a] = contacts_.rn[a];
        if (d == 2) warm_start_[d * a + 1] = contacts_.rt[a];
      }
      solve_step(report, d, nc);
      // A backend that refused the problem leaves no iterate; a non-finite one is no use.
      if (report.solver.status == SolverStatus::invalid_input || solution_.r.size() != d * nc ||
          !solution_.r.allFinite()) {
        solution_.r = Vector::Zero(d * nc);
        solution_.u = problem_.q;
      }
    }
    report.solve_seconds = seconds_since(start);
  }

  start = Clock::now();
  update_state(solution_.r, d);
  if (nc > 0 && options_.overlap_removal == OverlapRemoval::projection && options_.overlap_correction > 0.0 &&
      report.solver.status != SolverStatus::linear_solve_failed)
    project_overlaps(d, report);
  time_ += options_.time_step;
  ++step_;
  report.step = step_;
  report.time = time_;
  report.update_seconds = seconds_since(start);
  return report;
}

const LocalProblem& Simulation::local_problem() const {
  if (delassus_pending_) {
    Vector q;
    if (!assembler_.assemble(H_, f_, w_, problem_.W, q))
      throw std::logic_error("Simulation::local_problem: Delassus assembly failed: " + assembler_.message());
    delassus_pending_ = false;
  }
  return problem_;
}

void Simulation::contact_forces(BodyForces& out) const {
  nscd::contact_forces(bodies_, contacts_, options_.time_step, out);
}

void Simulation::dump_step(const std::string& path) const {
  FclibFile file;
  file.kind = FclibKind::local;
  LocalProblem& local = file.local;
  Solution solution;
  const LocalProblem& problem = local_problem();  // W assembled
  const int nc = problem.contacts();
  if (problem.dimension == 2) {
    local = problem;
    solution = solution_;
  } else {
    // d = 1 -> 2: W_NN as it is, W_TT = W_NN per contact, q_T = 0, r_T = u_T = 0.
    std::vector<Eigen::Triplet<double, int>> entries;
    entries.reserve(static_cast<std::size_t>(problem.W.nonZeros()) + nc);
    for (int col = 0; col < problem.W.outerSize(); ++col)
      for (SparseMatrix::InnerIterator it(problem.W, col); it; ++it) {
        entries.emplace_back(2 * static_cast<int>(it.row()), 2 * col, it.value());
        if (it.row() == col) entries.emplace_back(2 * col + 1, 2 * col + 1, it.value());
      }
    local.dimension = 2;
    local.W.resize(2 * nc, 2 * nc);
    local.W.setFromTriplets(entries.begin(), entries.end());
    local.q = Vector::Zero(2 * nc);
    local.mu = problem.mu;
    solution.r = Vector::Zero(2 * nc);
    solution.u = Vector::Zero(2 * nc);
    for (int a = 0; a < nc; ++a) {
      local.q[2 * a] = problem.q[a];
      solution.r[2 * a] = solution_.r[a];
      solution.u[2 * a] = solution_.u[a];
    }
  }
  std::ostringstream description;
  description.precision(17);
  description << "step " << step_ << " at t = " << time_ << " s, h = " << options_.time_step
              << " s, theta = " << options_.theta << ", " << nc << " point contacts, " << bodies_.size()
              << " bodies";
  local.info.title = "nscd time step";
  local.info.description = description.str();
  local.info.math_info = problem.dimension == 2
                             ? "Moreau-Jean step: W = H^T M^-1 H, q = H^T v_free + w (formulation.md 1-2)"
                             : "Moreau-Jean step solved normal-only (mu = 0); tangential rows decoupled: W_TT = W_NN, "
                               "q_T = 0 (formulation.md 1-2)";
  // The step's warm start (the previous step's impulses matched by contact identity) as
  // /guesses/1, so that a bench run on the file can start where the engine started.
  if (warm_start_.size() == problem.size() && nc > 0) {
    Solution guess;
    guess.r = Vector::Zero(local.size());
    for (int a = 0; a < nc; ++a)
      for (int i = 0; i < problem.dimension; ++i)
        guess.r[2 * a + i] = warm_start_[problem.dimension * a + i];
    guess.u = local.W * guess.r + local.q;
    file.guesses.push_back(std::move(guess));
  }
  file.solution = std::move(solution);
  write_fclib(path, file);
}

void Simulation::dump_global_step(const std::string& path) const {
  const int nc = problem_.contacts();
  if (problem_.dimension != 2 || nc == 0 || H_.cols() != 2 * nc || solution_.r.size() != 2 * nc)
    throw FclibError(path + ": the last step has no frictional contact problem to write in the global form "
                            "(no contacts, or solved normal-only: set shortcuts = false)");
  FclibFile file;
  file.kind = FclibKind::global;
  GlobalProblem& global = file.global;
  global.dimension = 2;
  global.M = M_;
  global.H = H_;
  global.f = f_;
  global.w = w_;
  global.mu = problem_.mu;
  std::ostringstream description;
  description.precision(17);
  description << "step " << step_ << " at t = " << time_ << " s, h = " << options_.time_step
              << " s, theta = " << options_.theta << ", " << nc << " point contacts, " << bodies_.size()
              << " bodies, " << M_.rows() << " free DOFs";
  global.info.title = "nscd time step";
  global.info.description = description.str();
  global.info.math_info = "Moreau-Jean step: M v = H r + f, u = H^T v + w, f = M v_free (formulation.md 1-2)";
  // v = M^-1 (H r + f) and u = H^T v + w of an impulse r (M is diagonal).
  const auto completed = [&](const Vector& r) {
    Solution s;
    s.r = r;
    s.v = H_ * r + f_;
    for (int i = 0; i < s.v.size(); ++i) s.v[i] /= M_.valuePtr()[i];  // one entry per column
    s.u = H_.transpose() * s.v + w_;
    return s;
  };
  if (warm_start_.size() == 2 * nc) file.guesses.push_back(completed(warm_start_));
  write_fclib(path, file);
}

}  // namespace nscd
