// nscd._nscd: the C++ side of the Python module nscd (python/nscd/__init__.py wraps it).
//
// Problems hold their matrices as Eigen types: pybind11 converts scipy.sparse (and
// dense numpy) matrices to compressed columns and numpy vectors to Eigen vectors when
// a problem is built or a field assigned; reading a field returns a copy (numpy arrays,
// scipy.sparse.csc_matrix). Solves release the GIL. Bad input raises ValueError
// (std::invalid_argument) with the library's one-line message; FCLIB and snapshot
// files raise nscd.FclibError and nscd.SnapshotError.

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "formulation/delassus.hpp"
#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "nscd/version.hpp"
#include "solvers/defaults.hpp"
#include "solvers/solve.hpp"

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <sstream>
#include <stdexcept>

namespace py = pybind11;
using namespace nscd;

namespace {

// Consistency of a local problem (sizes, finite values, mu >= 0): check_inputs without
// a backend. Throws std::invalid_argument.
void check_local(const LocalProblem& problem) {
  if (problem.dimension != 2 && problem.dimension != 3)
    throw std::invalid_argument("dimension must be 2 or 3 (got " + std::to_string(problem.dimension) + ")");
  SolverReport report;
  if (!check_inputs(problem, SolverOptions{}, Vector(), report)) throw std::invalid_argument(report.message);
}

void check_global(const GlobalProblem& p) {
  std::ostringstream msg;
  const long m = p.size(), n = p.M.rows();
  if (p.dimension != 2 && p.dimension != 3)
    msg << "dimension must be 2 or 3 (got " << p.dimension << ")";
  else if (p.M.rows() != p.M.cols())
    msg << "M is " << p.M.rows() << " x " << p.M.cols() << ", expected a square matrix";
  else if (p.H.rows() != n || p.H.cols() != m)
    msg << "H is " << p.H.rows() << " x " << p.H.cols() << ", expected " << n << " x " << m
        << " (dofs x dimension * contacts)";
  else if (p.f.size() != n)
    msg << "f has " << p.f.size() << " entries, expected " << n;
  else if (p.w.size() != m)
    msg << "w has " << p.w.size() << " entries, expected " << m;
  else if (!p.f.allFinite() || !p.w.allFinite() || !p.mu.allFinite())
    msg << "f, w or mu contains a non-finite value";
  else if (p.mu.size() > 0 && p.mu.minCoeff() < 0.0)
    msg << "mu must be >= 0";
  if (msg.tellp() != 0) throw std::invalid_argument(msg.str());
}

// d from the sizes when not given: len(q) / len(mu).
int dimension_of(int given, long rows, long contacts, const char* vector) {
  if (given != 0) return given;
  if (contacts <= 0 || rows % contacts != 0)
    throw std::invalid_argument(std::string("cannot infer the dimension from len(") + vector + ") = " +
                                std::to_string(rows) + " and len(mu) = " + std::to_string(contacts) +
                                ": pass dimension=2 or 3");
  return static_cast<int>(rows / contacts);
}

// A Vector field read as a numpy copy (writable, owned by Python: no view into the
// problem's storage, which a later assignment may reallocate) and assigned from an array.
template <class Class>
auto copy_of(Vector Class::*field) {
  return [field](const Class& self) { return Vector(self.*field); };
}
template <class Class>
auto assign_to(Vector Class::*field) {
  return [field](Class& self, Vector value) { self.*field = std::move(value); };
}

template <class T>
py::array_t<T> to_numpy(const std::vector<T>& values) {
  py::array_t<T> out(static_cast<py::ssize_t>(values.size()));
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}

py::dict history_dict(const SolverReport& report) {
  const auto n = static_cast<py::ssize_t>(report.history.size());
  py::array_t<int> iteration(n);
  py::array_t<double> seconds(n), error(n);
  for (py::ssize_t k = 0; k < n; ++k) {
    iteration.mutable_at(k) = report.history[k].iteration;
    seconds.mutable_at(k) = report.history[k].seconds;
    error.mutable_at(k) = report.history[k].error;
  }
  py::dict out;
  out["iteration"] = iteration;
  out["seconds"] = seconds;
  out["error"] = error;
  return out;
}

// A std::vector<T> field of a flat-array struct as a numpy property (copy in, copy out).
template <class Class, class T>
void array_property(py::class_<Class>& cls, const char* name, std::vector<T> Class::*field, const char* doc) {
  cls.def_property(
      name, [field](const Class& self) { return to_numpy(self.*field); },
      [field](Class& self, py::array_t<T, py::array::c_style | py::array::forcecast> values) {
        if (values.ndim() != 1) throw std::invalid_argument("expected a one-dimensional array");
        (self.*field).assign(values.data(), values.data() + values.size());
      },
      doc);
}

}  // namespace

PYBIND11_MODULE(_nscd, m) {
  m.doc() = "nscd: frictional contact problems, solvers and a 2D granular engine (C++ core)";
  m.attr("__version__") = version_string;
  py::register_exception<FclibError>(m, "FclibError", PyExc_RuntimeError);
  py::register_exception<SnapshotError>(m, "SnapshotError", PyExc_RuntimeError);

  // ------------------------------------------------------------------ problems
  py::class_<LocalProblem>(m, "LocalProblem",
                           "u = W r + q with Coulomb's law at each contact (formulation.md section 2)")
      .def(py::init([](SparseMatrix W, Vector q, Vector mu, int dimension) {
             LocalProblem p;
             p.dimension = dimension_of(dimension, q.size(), mu.size(), "q");
             p.W = std::move(W);
             p.q = std::move(q);
             p.mu = std::move(mu);
             check_local(p);
             return p;
           }),
           py::arg("W"), py::arg("q"), py::arg("mu"), py::arg("dimension") = 0)
      .def_readwrite("dimension", &LocalProblem::dimension)
      .def_readwrite("W", &LocalProblem::W)
      .def_property("q", copy_of(&LocalProblem::q), assign_to(&LocalProblem::q))
      .def_property("mu", copy_of(&LocalProblem::mu), assign_to(&LocalProblem::mu))
      .def_property_readonly("contacts", &LocalProblem::contacts)
      .def_property_readonly("size", &LocalProblem::size)
      .def_property_readonly("title", [](const LocalProblem& p) { return p.info.title; })
      .def("check", &check_local, "raises ValueError when the problem is inconsistent")
      .def("__repr__", [](const LocalProblem& p) {
        return "<nscd.LocalProblem d=" + std::to_string(p.dimension) + " contacts=" + std::to_string(p.contacts()) +
               ">";
      });

  py::class_<GlobalProblem>(m, "GlobalProblem",
                            "M v = H r + f, u = H^T v + w with Coulomb's law at each contact")
      .def(py::init([](SparseMatrix M, SparseMatrix H, Vector f, Vector w, Vector mu, int dimension) {
             GlobalProblem p;
             p.dimension = dimension_of(dimension, w.size(), mu.size(), "w");
             p.M = std::move(M);
             p.H = std::move(H);
             p.f = std::move(f);
             p.w = std::move(w);
             p.mu = std::move(mu);
             check_global(p);
             return p;
           }),
           py::arg("M"), py::arg("H"), py::arg("f"), py::arg("w"), py::arg("mu"), py::arg("dimension") = 0)
      .def_readwrite("dimension", &GlobalProblem::dimension)
      .def_readwrite("M", &GlobalProblem::M)
      .def_readwrite("H", &GlobalProblem::H)
      .def_property("f", copy_of(&GlobalProblem::f), assign_to(&GlobalProblem::f))
      .def_property("w", copy_of(&GlobalProblem::w), assign_to(&GlobalProblem::w))
      .def_property("mu", copy_of(&GlobalProblem::mu), assign_to(&GlobalProblem::mu))
      .def_property_readonly("contacts", &GlobalProblem::contacts)
      .def_property_readonly("size", &GlobalProblem::size)
      .def_property_readonly("dofs", &GlobalProblem::dofs)
      .def_property_readonly("title", [](const GlobalProblem& p) { return p.info.title; })
      .def("check", &check_global, "raises ValueError when the problem is inconsistent")
      .def("reduce",
           [](const GlobalProblem& p) {
             check_global(p);
             DelassusAssembler assembler;
             LocalProblem local;
             if (!assembler.reduce(p, local)) throw std::invalid_argument("Delassus assembly failed: " + assembler.message());
             local.factors = {};  // W is assembled: the local problem stands alone
             return local;
           },
           "the local problem W = H^T M^-1 H, q = H^T M^-1 f + w")
      .def("__repr__", [](const GlobalProblem& p) {
        return "<nscd.GlobalProblem d=" + std::to_string(p.dimension) + " contacts=" + std::to_string(p.contacts()) +
               " dofs=" + std::to_string(p.dofs()) + ">";
      });

  py::class_<Solution>(m, "Solution", "impulses r, local velocities u (and v for a global problem)")
      .def(py::init([](Vector r, Vector u, Vector v) { return Solution{std::move(r), std::move(u), std::move(v)}; }),
           py::arg("r"), py::arg("u"), py::arg("v") = Vector())
      .def_property("r", copy_of(&Solution::r), assign_to(&Solution::r))
      .def_property("u", copy_of(&Solution::u), assign_to(&Solution::u))
      .def_property("v", copy_of(&Solution::v), assign_to(&Solution::v));

  m.def("local_error",
        [](const LocalProblem& p, const Vector& r) {
          check_local(p);
          if (r.size() != p.size()) throw std::invalid_argument("r has " + std::to_string(r.size()) +
                                                                " entries, expected " + std::to_string(p.size()));
          return local_error(p, r).error;
        },
        py::arg("problem"), py::arg("r"), "err(r) of formulation.md section 4 on a local problem");

  // ------------------------------------------------------------------ options and report
  py::enum_<SweepOrder>(m, "SweepOrder")
      .value("forward", SweepOrder::forward)
      .value("backward", SweepOrder::backward)
      .value("symmetric", SweepOrder::symmetric)
      .value("shuffled", SweepOrder::shuffled)
      .value("coloured", SweepOrder::coloured)
      .value("domains", SweepOrder::domains);
  py::enum_<NsgsStepRule>(m, "NsgsStepRule")
      .value("exact", NsgsStepRule::exact)
      .value("spectral", NsgsStepRule::spectral)
      .value("trace", NsgsStepRule::trace)
      .value("normal", NsgsStepRule::normal);
  py::enum_<SolverOptions::FbNewton::LinearSolver>(m, "LinearSolver")
      .value("klu", SolverOptions::FbNewton::LinearSolver::klu)
      .value("umfpack", SolverOptions::FbNewton::LinearSolver::umfpack);

  using O = SolverOptions;
  py::class_<O::Nsgs>(m, "NsgsOptions")
      .def_readwrite("relaxation", &O::Nsgs::relaxation)
      .def_readwrite("sweep", &O::Nsgs::sweep)
      .def_readwrite("seed", &O::Nsgs::seed)
      .def_readwrite("domains", &O::Nsgs::domains)
      .def_readwrite("local_max_iterations", &O::Nsgs::local_max_iterations)
      .def_readwrite("skip_after", &O::Nsgs::skip_after)
      .def_readwrite("revisit_every", &O::Nsgs::revisit_every)
      .def_readwrite("step_rule", &O::Nsgs::step_rule)
      .def_readwrite("projection_steps", &O::Nsgs::projection_steps)
      .def_readwrite("predict_check", &O::Nsgs::predict_check)
      .def_readwrite("use_factors", &O::Nsgs::use_factors)
      .def_readwrite("pack_factors", &O::Nsgs::pack_factors)
      .def_readwrite("anderson_memory", &O::Nsgs::anderson_memory)
      .def_readwrite("anderson_restart_growth", &O::Nsgs::anderson_restart_growth)
      .def_readwrite("pair_correlation", &O::Nsgs::pair_correlation);
  py::class_<O::FbNewton>(m, "FbNewtonOptions")
      .def_readwrite("linear_solver", &O::FbNewton::linear_solver)
      .def_readwrite("warmup_sweeps", &O::FbNewton::warmup_sweeps)
      .def_readwrite("regularization", &O::FbNewton::regularization)
      .def_readwrite("max_regularization", &O::FbNewton::max_regularization)
      .def_readwrite("regularization_increases", &O::FbNewton::regularization_increases)
      .def_readwrite("max_line_search", &O::FbNewton::max_line_search)
      .def_readwrite("armijo", &O::FbNewton::armijo)
      .def_readwrite("fallback_sweeps", &O::FbNewton::fallback_sweeps);
  py::class_<O::Lemke>(m, "LemkeOptions").def_readwrite("zero_tolerance", &O::Lemke::zero_tolerance);
  py::class_<O::Nlopt>(m, "NloptOptions")
      .def_readwrite("xtol_rel", &O::Nlopt::xtol_rel)
      .def_readwrite("ftol_rel", &O::Nlopt::ftol_rel)
      .def_readwrite("max_evaluations", &O::Nlopt::max_evaluations)
      .def_readwrite("vector_storage", &O::Nlopt::vector_storage)
      .def_readwrite("subproblem_tolerance", &O::Nlopt::subproblem_tolerance)
      .def_readwrite("proximal", &O::Nlopt::proximal);
  py::class_<O::Pg>(m, "PgOptions")
      .def_readwrite("accelerate", &O::Pg::accelerate)
      .def_readwrite("restart", &O::Pg::restart)
      .def_readwrite("contact_scaling", &O::Pg::contact_scaling)
      .def_readwrite("power_iterations", &O::Pg::power_iterations)
      .def_readwrite("lipschitz_decrease", &O::Pg::lipschitz_decrease)
      .def_readwrite("outer_loop", &O::Pg::outer_loop)
      .def_readwrite("outer_ratio", &O::Pg::outer_ratio);
  py::class_<O::Ipm>(m, "IpmOptions")
      .def_readwrite("step_fraction", &O::Ipm::step_fraction)
      .def_readwrite("initial_slack", &O::Ipm::initial_slack)
      .def_readwrite("linearise_friction", &O::Ipm::linearise_friction)
      .def_readwrite("smoothing", &O::Ipm::smoothing)
      .def_readwrite("lag_sign_flips", &O::Ipm::lag_sign_flips)
      .def_readwrite("damping", &O::Ipm::damping)
      .def_readwrite("stall_iterations", &O::Ipm::stall_iterations)
      .def_readwrite("use_warm_start", &O::Ipm::use_warm_start)
      .def_readwrite("warm_start_shift", &O::Ipm::warm_start_shift);
  py::class_<O>(m, "SolverOptions", "one set of options per solve (solvers/options.hpp)")
      .def(py::init<>())
      .def_readwrite("tolerance", &O::tolerance)
      .def_readwrite("max_iterations", &O::max_iterations)
      .def_readwrite("time_limit", &O::time_limit)
      .def_readwrite("record_history", &O::record_history)
      .def_readwrite("verbosity", &O::verbosity)
      .def_readwrite("check_every", &O::check_every)
      .def_readwrite("threads", &O::threads)
      .def_readwrite("on_evaluation", &O::on_evaluation,
                     "f(iteration, error, r) -> bool, called at each error evaluation with the iterate it was "
                     "measured at; True stops the solve (status 'stopped'); None: never called")
      .def_readwrite("nsgs", &O::nsgs)
      .def_readwrite("fb_newton", &O::fb_newton)
      .def_readwrite("lemke", &O::lemke)
      .def_readwrite("nlopt", &O::nlopt)
      .def_readwrite("pg", &O::pg)
      .def_readwrite("ipm", &O::ipm)
      .def("validate", [](const O& o) { return o.validate(); }, "empty if valid, else what is wrong");

  py::class_<SolverReport>(m, "SolverReport", "status, error, iterations, seconds and history of one solve")
      .def_property_readonly("status", [](const SolverReport& r) { return std::string(to_string(r.status)); })
      .def_property_readonly("converged", &SolverReport::converged)
      .def_readonly("message", &SolverReport::message)
      .def_readonly("solver", &SolverReport::solver)
      .def_readonly("iterations", &SolverReport::iterations)
      .def_readonly("error", &SolverReport::error)
      .def_readonly("max_contact_error", &SolverReport::max_contact_error)
      .def_readonly("equation_residual", &SolverReport::equation_residual)
      .def_readonly("seconds", &SolverReport::seconds)
      .def_property_readonly("history", &history_dict,
                             "dict of numpy arrays: iteration, seconds, error (one entry per evaluation)")
      .def("__repr__", [](const SolverReport& r) {
        std::ostringstream out;
        out << "<nscd.SolverReport " << r.solver << " " << to_string(r.status) << " err=" << r.error
            << " iterations=" << r.iterations << " seconds=" << r.seconds << ">";
        return out.str();
      });

  py::class_<SolveResult>(m, "SolveResult")
      .def_readonly("solution", &SolveResult::solution)
      .def_readonly("report", &SolveResult::report);

  // ------------------------------------------------------------------ solvers
  m.def("solvers", &solver_list, "the registered backends' names");
  m.def("standalone_solver_options", &standalone_solver_options,
        "the options `nscd solve` starts from (SolverOptions() with check_every = 25)");
  m.def("solver_info", [](const std::string& name) {
    const SolverEntry& e = solver_entry(name);
    py::dict d;
    d["name"] = e.name;
    d["description"] = e.description;
    d["supports_2d"] = e.supports_2d;
    d["supports_3d"] = e.supports_3d;
    d["max_contacts"] = e.max_contacts;
    return d;
  });
  m.def("unsupported_reason", [](const std::string& name, int dimension, int contacts) {
    return unsupported_reason(solver_entry(name), dimension, contacts);
  });

  py::class_<ContactSolver>(m, "ContactSolver", "a backend set up once and solved many times")
      .def(py::init<const std::string&, const SolverOptions&>(), py::arg("solver"), py::arg("options"))
      .def_property_readonly("name", &ContactSolver::name)
      .def_property_readonly("options", &ContactSolver::options)
      .def("set_options", &ContactSolver::set_options)
      .def("solve_local",
           [](ContactSolver& s, const LocalProblem& p, const Vector& warm_start) {
             py::gil_scoped_release release;
             return s.solve(p, warm_start);
           })
      .def("solve_global", [](ContactSolver& s, const GlobalProblem& p, const Vector& warm_start) {
        py::gil_scoped_release release;
        return s.solve(p, warm_start);
      });

  // ------------------------------------------------------------------ FCLIB files
  py::class_<FclibFile>(m, "FclibFile")
      .def_property_readonly("kind", [](const FclibFile& f) { return f.kind == FclibKind::local ? "local" : "global"; })
      .def_property_readonly("problem",
                             [](const FclibFile& f) -> py::object {
                               if (f.kind == FclibKind::local) return py::cast(f.local);
                               return py::cast(f.global);
                             })
      .def_readonly("solution", &FclibFile::solution)
      .def_readonly("guesses", &FclibFile::guesses)
      .def_property_readonly("dimension", &FclibFile::dimension)
      .def_property_readonly("contacts", &FclibFile::contacts);
  m.def("read_fclib", &read_fclib, py::arg("path"), "reads an FCLIB file (raises nscd.FclibError)");
  m.def("_write_fclib_local",
        [](const std::string& path, const LocalProblem& p, std::optional<Solution> solution,
           std::vector<Solution> guesses, const std::string& storage) {
          check_local(p);
          FclibFile f;
          f.kind = FclibKind::local;
          f.local = p;
          f.solution = std::move(solution);
          f.guesses = std::move(guesses);
          const SparseStorage s = storage == "csr" ? SparseStorage::compressed_row
                                  : storage == "triplet" ? SparseStorage::triplet
                                                         : SparseStorage::compressed_column;
          write_fclib(path, f, s);
        });
  m.def("_write_fclib_global",
        [](const std::string& path, const GlobalProblem& p, std::optional<Solution> solution,
           std::vector<Solution> guesses, const std::string& storage) {
          check_global(p);
          FclibFile f;
          f.kind = FclibKind::global;
          f.global = p;
          f.solution = std::move(solution);
          f.guesses = std::move(guesses);
          const SparseStorage s = storage == "csr" ? SparseStorage::compressed_row
                                  : storage == "triplet" ? SparseStorage::triplet
                                                         : SparseStorage::compressed_column;
          write_fclib(path, f, s);
        });

  // ------------------------------------------------------------------ engine
  py::enum_<ShapeKind>(m, "ShapeKind")
      .value("disk", ShapeKind::disk)
      .value("rcr", ShapeKind::rcr)
      .value("wall", ShapeKind::wall);
  py::class_<Bodies> bodies(m, "Bodies", "rigid bodies of a 2D scene as flat arrays (contact/bodies.hpp)");
  bodies.def(py::init<>())
      .def("add_disk", &Bodies::add_disk, py::arg("x"), py::arg("y"), py::arg("radius"), py::arg("density"),
           py::arg("material") = 0)
      .def("add_rcr", &Bodies::add_rcr, py::arg("x"), py::arg("y"), py::arg("theta"), py::arg("cap_radius"),
           py::arg("half_length"), py::arg("density"), py::arg("material") = 0)
      .def("add_wall", &Bodies::add_wall, py::arg("x0"), py::arg("y0"), py::arg("x1"), py::arg("y1"),
           py::arg("thickness"), py::arg("mass") = 1.0, py::arg("material") = 1)
      .def("__len__", &Bodies::size)
      .def_property_readonly("shape", [](const Bodies& b) {
        py::array_t<int> out(b.size());
        for (int k = 0; k < b.size(); ++k) out.mutable_at(k) = static_cast<int>(b.shape[k]);
        return out;
      });
  array_property(bodies, "x", &Bodies::x, "centre of mass x (m)");
  array_property(bodies, "y", &Bodies::y, "centre of mass y (m)");
  array_property(bodies, "theta", &Bodies::theta, "orientation (rad)");
  array_property(bodies, "vx", &Bodies::vx, "velocity x (m/s)");
  array_property(bodies, "vy", &Bodies::vy, "velocity y (m/s)");
  array_property(bodies, "omega", &Bodies::omega, "angular velocity (rad/s)");
  array_property(bodies, "radius", &Bodies::radius, "disk radius, cap radius, wall half thickness (m)");
  array_property(bodies, "half_length", &Bodies::half_length, "half length of the core segment (m)");
  array_property(bodies, "mass", &Bodies::mass, "kg");
  array_property(bodies, "inertia", &Bodies::inertia, "kg m^2");
  array_property(bodies, "material", &Bodies::material, "material group");
  m.def("kinetic_energy", &kinetic_energy, py::arg("bodies"));

  py::class_<Contacts> contacts(m, "Contacts", "point contacts of one step as flat arrays");
  contacts.def("__len__", &Contacts::size);
  array_property(contacts, "body_i", &Contacts::body_i, "first body (n points from j to i)");
  array_property(contacts, "body_j", &Contacts::body_j, "second body");
  array_property(contacts, "px", &Contacts::px, "contact point x (m)");
  array_property(contacts, "py", &Contacts::py, "contact point y (m)");
  array_property(contacts, "nx", &Contacts::nx, "unit normal x");
  array_property(contacts, "ny", &Contacts::ny, "unit normal y");
  array_property(contacts, "gap", &Contacts::gap, "gap (m), < 0 when overlapping");
  array_property(contacts, "rn", &Contacts::rn, "normal impulse over the step (N s)");
  array_property(contacts, "rt", &Contacts::rt, "tangential impulse over the step (N s)");

  py::class_<StepOptions>(m, "StepOptions", "time stepping options (contact/stepper.hpp)")
      .def(py::init<>())
      .def_readwrite("time_step", &StepOptions::time_step)
      .def_readwrite("theta", &StepOptions::theta)
      .def_readwrite("gravity", &StepOptions::gravity)
      .def_readwrite("gravity_on", &StepOptions::gravity_on)
      .def_property(
          "alert_distance", [](const StepOptions& o) { return o.detection.alert_distance; },
          [](StepOptions& o, double d) { o.detection.alert_distance = d; })
      .def_property(
          "verlet_skin", [](const StepOptions& o) { return o.detection.verlet_skin; },
          [](StepOptions& o, double d) { o.detection.verlet_skin = d; },
          "the Verlet list's margin (m; 0: the grid every step); the contacts are the same with any skin")
      .def_readwrite("alert_velocity_factor", &StepOptions::alert_velocity_factor)
      .def_readwrite("overlap_correction", &StepOptions::overlap_correction)
      .def_readwrite("solver", &StepOptions::solver)
      .def_readwrite("solver_options", &StepOptions::solver_options)
      .def_readwrite("fallback_solver", &StepOptions::fallback_solver, "the hybrid policy's second backend ('': none)")
      .def_readwrite("fallback_after", &StepOptions::fallback_after,
                     "a fallback try every this many iterations of `solver`, which goes on undisturbed (0: only at its cap)")
      .def_readwrite("fallback_max_iterations", &StepOptions::fallback_max_iterations)
      .def_readwrite("fallback_try_iterations", &StepOptions::fallback_try_iterations,
                     "the cap of each try every fallback_after iterations")
      .def_readwrite("shortcuts", &StepOptions::shortcuts)
      .def("set_friction", [](StepOptions& o, int a, int b, double mu) { o.friction.set(a, b, mu); },
           py::arg("group_a"), py::arg("group_b"), py::arg("mu"))
      .def("friction", [](const StepOptions& o, int a, int b) {
        if (a < 0 || b < 0 || a >= o.friction.groups || b >= o.friction.groups)
          throw std::invalid_argument("material group out of range");
        return o.friction(a, b);
      })
      .def("validate", &StepOptions::validate);

  py::class_<StepReport>(m, "StepReport")
      .def_readonly("step", &StepReport::step)
      .def_readonly("time", &StepReport::time)
      .def_readonly("contacts", &StepReport::contacts)
      .def_readonly("dimension", &StepReport::dimension)
      .def_readonly("solver", &StepReport::solver)
      .def_readonly("fallback", &StepReport::fallback, "the hybrid policy's second backend ran on this step")
      .def_readonly("first_error", &StepReport::first_error)
      .def_property_readonly("iterations", &StepReport::iterations, "iterations of the step's backends together")
      .def_property_readonly("seconds", &StepReport::seconds);

  py::class_<Simulation>(m, "Simulation", "Moreau-Jean time stepping of a 2D scene")
      .def(py::init<Bodies, StepOptions>(), py::arg("bodies"), py::arg("options") = StepOptions{})
      .def("step",
           [](Simulation& s) {
             py::gil_scoped_release release;
             return s.step();
           })
      .def("run",
           [](Simulation& s, int steps) {
             py::gil_scoped_release release;
             StepReport last;
             for (int k = 0; k < steps; ++k) last = s.step();
             return last;
           },
           py::arg("steps"), "steps() times step(); returns the last step's report")
      .def_property(
          "bodies", [](Simulation& s) -> Bodies& { return s.bodies(); },
          [](Simulation& s, const Bodies& b) { s.bodies() = b; }, py::return_value_policy::reference_internal)
      .def_property_readonly(
          "contacts", [](Simulation& s) -> Contacts& { return s.contacts(); },
          py::return_value_policy::reference_internal)
      .def_property_readonly("options", &Simulation::options)
      .def("set_options", &Simulation::set_options)
      .def_property_readonly("time", &Simulation::time)
      .def_property_readonly("step_index", &Simulation::step_index)
      .def("contact_forces",
           [](const Simulation& s) {
             BodyForces f;
             s.contact_forces(f);
             py::dict out;
             out["fx"] = to_numpy(f.fx);
             out["fy"] = to_numpy(f.fy);
             out["moment"] = to_numpy(f.moment);
             return out;
           },
           "contact forces r / h on each body: dict of arrays fx, fy (N), moment (N m)")
      .def("local_problem", &Simulation::local_problem, "the last step's local problem")
      .def("dump_step", &Simulation::dump_step, py::arg("path"));

  m.def("write_snapshot", &write_snapshot, py::arg("path"), py::arg("simulation"), py::arg("metadata") = Metadata{});
  m.def("read_snapshot",
        [](const std::string& path) {
          Snapshot snapshot = read_snapshot(path);
          return py::make_tuple(py::cast(std::move(snapshot.simulation)), py::cast(snapshot.metadata));
        },
        py::arg("path"), "(simulation, metadata) from a snapshot file (raises nscd.SnapshotError)");
}
