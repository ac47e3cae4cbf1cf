// libFuzzer target on the FCLIB reader (formulation/fclib.hpp), built only with
// -DNSCD_FUZZ=ON and clang (scripts/fuzz runs it; not part of CI or scripts/test).
//
// The bytes are an HDF5 file image handed to the real reader, read_fclib_image,
// which shares every check with read_fclib(path). A rejection (FclibError, the
// reader's documented failure) is the expected outcome for bad input. Anything
// else is a finding: a crash, a sanitizer report, a leak, another exception type,
// or an accepted problem that breaks what the reader promises:
//   - sizes agree (d in {2, 3}, W square d*nc, M square, H ndof x d*nc, vectors,
//     solution and guesses of the right lengths) and every stored value is finite,
//     every index in range (checked here independently, entry by entry);
//   - the error measure can be evaluated (u = W r + q, the natural map);
//   - the same bytes read through a file (read_fclib(path)) give the same problem
//     (or fail to open there: HDF5's file and in-memory drivers differ slightly on
//     corrupt headers, e.g. "attempting I/O in temporary file space" with sec2 only);
//   - the problem writes back (write_fclib, which re-checks everything) and reads
//     back identical, in the storage picked from the input's size;
//   - no HDF5 identifier is left open afterwards, accepted or not.

#include "formulation/error.hpp"
#include "formulation/fclib.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using nscd::FclibFile;
using nscd::FclibKind;

// Stops the run with a message: libFuzzer saves the input as a crash.
[[noreturn]] void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz_fclib_reader: accepted an inconsistent problem: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

void expect(bool condition, const std::string& what) {
  if (!condition) finding(what);
}

void expect_finite(const nscd::Vector& vector, const std::string& name) {
  for (Eigen::Index k = 0; k < vector.size(); ++k)
    expect(std::isfinite(vector[k]), name + " has a non-finite entry");
}

// A matrix of the given shape whose stored entries are in range and finite.
void expect_matrix(const nscd::SparseMatrix& matrix, long long rows, long long cols,
                   const std::string& name) {
  expect(matrix.rows() == rows && matrix.cols() == cols, name + " has the wrong shape");
  for (int column = 0; column < matrix.outerSize(); ++column)
    for (nscd::SparseMatrix::InnerIterator entry(matrix, column); entry; ++entry) {
      expect(entry.row() >= 0 && entry.row() < rows, name + " has a row index out of range");
      expect(std::isfinite(entry.value()), name + " has a non-finite entry");
    }
}

void expect_solution(const nscd::Solution& solution, long long size, long long dofs,
                     const std::string& name) {
  expect(solution.r.size() == size && solution.u.size() == size, name + ": r or u wrong length");
  expect(solution.v.size() == dofs, name + ": v of the wrong length");
  expect_finite(solution.r, name + "/r");
  expect_finite(solution.u, name + "/u");
  expect_finite(solution.v, name + "/v");
}

// What read_fclib promises about an accepted file; evaluates the residuals too.
void expect_consistent(const FclibFile& file) {
  const int d = file.dimension();
  expect(d == 2 || d == 3, "spacedim not 2 or 3");
  const long long size = static_cast<long long>(d) * file.contacts();
  long long dofs = 0;
  if (file.kind == FclibKind::local) {
    const nscd::LocalProblem& problem = file.local;
    expect(problem.size() == size, "size() differs from d * contacts");
    expect_matrix(problem.W, size, size, "W");
    expect(problem.q.size() == size, "q of the wrong length");
    expect_finite(problem.q, "q");
    expect_finite(problem.mu, "mu");
    expect((problem.mu.array() >= 0.0).all(), "negative mu");
    // The error measure of a zero and of the stored solution: W r + q and the cone.
    (void)nscd::local_error(problem, nscd::Vector::Zero(size));
    if (file.solution) (void)nscd::local_error(problem, file.solution->r);
  } else {
    const nscd::GlobalProblem& problem = file.global;
    dofs = problem.dofs();
    expect(problem.size() == size, "size() differs from d * contacts");
    expect_matrix(problem.M, dofs, dofs, "M");
    expect_matrix(problem.H, dofs, size, "H");
    expect(problem.f.size() == dofs && problem.w.size() == size, "f or w of the wrong length");
    expect_finite(problem.f, "f");
    expect_finite(problem.w, "w");
    expect_finite(problem.mu, "mu");
    expect((problem.mu.array() >= 0.0).all(), "negative mu");
    // u = H^T v + w and M v - H r - f, at zero and at the stored solution (q_reduced
    // would need a factorisation of M: w stands in for it, only the evaluation matters).
    (void)nscd::global_error(problem, problem.w, nscd::Vector::Zero(size),
                             nscd::Vector::Zero(dofs));
    if (file.solution)
      (void)nscd::global_error(problem, problem.w, file.solution->r, file.solution->v);
  }
  if (file.solution) expect_solution(*file.solution, size, dofs, "/solution");
  for (const nscd::Solution& guess : file.guesses) expect_solution(guess, size, dofs, "/guesses");
}

bool same_vector(const nscd::Vector& a, const nscd::Vector& b) {
  return a.size() == b.size() && (a.array() == b.array()).all();
}

bool same_matrix(const nscd::SparseMatrix& a, const nscd::SparseMatrix& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.nonZeros() != b.nonZeros()) return false;
  for (int column = 0; column < a.outerSize(); ++column) {
    nscd::SparseMatrix::InnerIterator x(a, column);
    nscd::SparseMatrix::InnerIterator y(b, column);
    for (; x && y; ++x, ++y)
      if (x.row() != y.row() || x.value() != y.value()) return false;
    if (x || y) return false;
  }
  return true;
}

bool same_solution(const nscd::Solution& a, const nscd::Solution& b) {
  return same_vector(a.r, b.r) && same_vector(a.u, b.u) && same_vector(a.v, b.v);
}

bool same_info(const nscd::ProblemInfo& a, const nscd::ProblemInfo& b) {
  return a.title == b.title && a.description == b.description && a.math_info == b.math_info;
}

bool same_file(const FclibFile& a, const FclibFile& b) {
  if (a.kind != b.kind || a.solution.has_value() != b.solution.has_value() ||
      a.guesses.size() != b.guesses.size())
    return false;
  if (a.kind == FclibKind::local) {
    if (a.local.dimension != b.local.dimension || !same_matrix(a.local.W, b.local.W) ||
        !same_vector(a.local.q, b.local.q) || !same_vector(a.local.mu, b.local.mu) ||
        !same_info(a.local.info, b.local.info))
      return false;
  } else {
    if (a.global.dimension != b.global.dimension || !same_matrix(a.global.M, b.global.M) ||
        !same_matrix(a.global.H, b.global.H) || !same_vector(a.global.f, b.global.f) ||
        !same_vector(a.global.w, b.global.w) || !same_vector(a.global.mu, b.global.mu) ||
        !same_info(a.global.info, b.global.info))
      return false;
  }
  if (a.solution && !same_solution(*a.solution, *b.solution)) return false;
  for (std::size_t k = 0; k < a.guesses.size(); ++k)
    if (!same_solution(a.guesses[k], b.guesses[k])) return false;
  return true;
}

// A folder of this process for the files of the round trips: under $NSCD_FUZZ_SCRATCH
// (scripts/fuzz sets it and removes it afterwards, crashed processes' folders
// included), else /dev/shm (in memory) or the temporary folder.
const fs::path& scratch() {
  static const fs::path folder = [] {
    std::error_code error;
    const char* chosen = std::getenv("NSCD_FUZZ_SCRATCH");
    const fs::path base = chosen != nullptr && *chosen != '\0' ? fs::path(chosen)
                          : fs::is_directory("/dev/shm", error) ? fs::path("/dev/shm")
                                                                : fs::temp_directory_path();
    fs::path path = base / ("nscd-fuzz-fclib-" + std::to_string(::getpid()));
    fs::create_directories(path);
    std::atexit([] { std::error_code ignored; fs::remove_all(scratch(), ignored); });
    return path;
  }();
  return folder;
}

// Reads the same bytes as a file, then writes the problem back and reads it again.
void expect_round_trips(const FclibFile& file, const std::uint8_t* data, std::size_t size) {
  const std::string input = (scratch() / "input.hdf5").string();
  {
    std::ofstream stream(input, std::ios::binary | std::ios::trunc);
    stream.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    expect(static_cast<bool>(stream), "cannot write the scratch file (not a reader finding)");
  }
  FclibFile from_path;
  try {
    from_path = nscd::read_fclib(input);
  } catch (const nscd::FclibError& error) {
    // Only HDF5's open may differ between its drivers; every check of ours must agree.
    if (std::string(error.what()).find(": cannot open the HDF5 file") == std::string::npos)
      finding(std::string("read_fclib(path) rejects what read_fclib_image accepted: ") +
              error.what());
    return;
  }
  expect(same_file(file, from_path), "read_fclib(path) and read_fclib_image disagree");

  const std::string output = (scratch() / "written.hdf5").string();
  const auto storage = static_cast<nscd::SparseStorage>(size % 3);
  try {
    nscd::write_fclib(output, file, storage);
  } catch (const nscd::FclibError& error) {
    finding(std::string("write_fclib rejects an accepted problem: ") + error.what());
  }
  FclibFile back;
  try {
    back = nscd::read_fclib(output);
  } catch (const nscd::FclibError& error) {
    finding(std::string("a written problem does not read back: ") + error.what());
  }
  expect(same_file(file, back), "the written problem reads back different");
}

// No file, group, dataset, attribute or named datatype of HDF5 is left open.
void expect_nothing_open() {
  expect(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0, "HDF5 identifiers left open");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FclibFile file;
  try {
    file = nscd::read_fclib_image(data, size);
  } catch (const nscd::FclibError&) {
    expect_nothing_open();
    return 0;  // rejected with the documented error: the expected outcome
  }
  // Any other exception escapes: libFuzzer reports it (uncaught exception, abort).
  expect_consistent(file);
  expect_round_trips(file, data, size);
  expect_nothing_open();
  return 0;
}
