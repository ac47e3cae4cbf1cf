// FCLIB reading and writing (formulation/fclib.hpp): the shared problems load with
// their documented sizes and satisfy their equations, files round-trip in all three
// sparse storages, and a corpus of malformed files is rejected with precise messages.

#include <catch2/catch.hpp>

#include "formulation/fclib.hpp"
#include "support.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <tuple>

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using nscd::FclibError;
using nscd::FclibFile;
using nscd::FclibKind;
using nscd::SparseStorage;

namespace {

// A fresh directory, removed with its contents at the end of the test.
class TemporaryDirectory {
 public:
  TemporaryDirectory() {
    std::string pattern = (fs::temp_directory_path() / "nscd-fclib-XXXXXX").string();
    REQUIRE(::mkdtemp(pattern.data()) != nullptr);
    path_ = pattern;
  }
  ~TemporaryDirectory() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

FclibFile read_shared(const std::string& name) {
  return nscd::read_fclib(nscd::test::shared_problem(name));
}

using Entry = std::tuple<int, int, double>;

// The stored entries of a matrix, column by column (read matrices are compressed and sorted).
std::vector<Entry> entries_of(const nscd::SparseMatrix& matrix) {
  std::vector<Entry> entries;
  for (int column = 0; column < matrix.outerSize(); ++column)
    for (nscd::SparseMatrix::InnerIterator entry(matrix, column); entry; ++entry)
      entries.emplace_back(static_cast<int>(entry.row()), column, entry.value());
  return entries;
}

// Same size and exactly the same stored entries.
void require_same_matrix(const nscd::SparseMatrix& a, const nscd::SparseMatrix& b) {
  REQUIRE(a.rows() == b.rows());
  REQUIRE(a.cols() == b.cols());
  REQUIRE(entries_of(a) == entries_of(b));
}

// Bitwise-equal vectors (empty ones included).
void require_same_vector(const nscd::Vector& a, const nscd::Vector& b) {
  REQUIRE(a.size() == b.size());
  REQUIRE((a.array() == b.array()).all());
}

void require_same_solution(const nscd::Solution& a, const nscd::Solution& b) {
  require_same_vector(a.r, b.r);
  require_same_vector(a.u, b.u);
  require_same_vector(a.v, b.v);
}

void require_same_info(const nscd::ProblemInfo& a, const nscd::ProblemInfo& b) {
  REQUIRE(a.title == b.title);
  REQUIRE(a.description == b.description);
  REQUIRE(a.math_info == b.math_info);
}

// Identical problems, solutions and guesses.
void require_same_file(const FclibFile& a, const FclibFile& b) {
  REQUIRE(a.kind == b.kind);
  if (a.kind == FclibKind::local) {
    REQUIRE(a.local.dimension == b.local.dimension);
    require_same_matrix(a.local.W, b.local.W);
    require_same_vector(a.local.q, b.local.q);
    require_same_vector(a.local.mu, b.local.mu);
    require_same_info(a.local.info, b.local.info);
  } else {
    REQUIRE(a.global.dimension == b.global.dimension);
    require_same_matrix(a.global.M, b.global.M);
    require_same_matrix(a.global.H, b.global.H);
    require_same_vector(a.global.f, b.global.f);
    require_same_vector(a.global.w, b.global.w);
    require_same_vector(a.global.mu, b.global.mu);
    require_same_info(a.global.info, b.global.info);
  }
  REQUIRE(a.solution.has_value() == b.solution.has_value());
  if (a.solution) require_same_solution(*a.solution, *b.solution);
  REQUIRE(a.guesses.size() == b.guesses.size());
  for (std::size_t k = 0; k < a.guesses.size(); ++k)
    require_same_solution(a.guesses[k], b.guesses[k]);
}

// Opens a file read-write and changes it with the HDF5 C API, to build malformed files.
class FileMutation {
 public:
  explicit FileMutation(const std::string& path)
      : file_(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {
    REQUIRE(file_ >= 0);
  }
  ~FileMutation() { H5Fclose(file_); }
  FileMutation(const FileMutation&) = delete;
  FileMutation& operator=(const FileMutation&) = delete;

  void remove(const std::string& path) {
    REQUIRE(H5Ldelete(file_, path.c_str(), H5P_DEFAULT) >= 0);
  }

  void add_group(const std::string& path) {
    const hid_t group = H5Gcreate2(file_, path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(group >= 0);
    H5Gclose(group);
  }

  // Overwrites element index of an existing dataset (HDF5 converts to the file's type).
  void set_integer(const std::string& path, hsize_t index, long long value) {
    set_element(path, index, H5T_NATIVE_LLONG, &value);
  }
  void set_double(const std::string& path, hsize_t index, double value) {
    set_element(path, index, H5T_NATIVE_DOUBLE, &value);
  }

  // Replaces (or adds) a 1-D dataset of the given file type.
  void replace_integers(const std::string& path, const std::vector<long long>& values,
                        hid_t file_type = H5T_STD_I32LE) {
    replace(path, file_type, H5T_NATIVE_LLONG, values.data(), values.size());
  }
  void replace_doubles(const std::string& path, const std::vector<double>& values) {
    replace(path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values.data(), values.size());
  }

  // Replaces (or adds) a 1-D float64 dataset of count elements that are never
  // written: no storage is allocated, the file stays small, reads give fill values.
  void replace_with_unwritten(const std::string& path, hsize_t count,
                              hid_t file_type = H5T_IEEE_F64LE) {
    replace(path, file_type, H5T_NATIVE_DOUBLE, nullptr, 0, count);
  }

  // Replaces a dataset by a scalar variable-length string.
  void replace_with_variable_string(const std::string& path, const std::string& text) {
    remove(path);
    const hid_t type = H5Tcopy(H5T_C_S1);
    REQUIRE(H5Tset_size(type, H5T_VARIABLE) >= 0);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t dataset =
        H5Dcreate2(file_, path.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(dataset >= 0);
    const char* data = text.c_str();
    REQUIRE(H5Dwrite(dataset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &data) >= 0);
    H5Dclose(dataset);
    H5Sclose(space);
    H5Tclose(type);
  }

 private:
  void set_element(const std::string& path, hsize_t index, hid_t memory_type, const void* value) {
    const hid_t dataset = H5Dopen2(file_, path.c_str(), H5P_DEFAULT);
    REQUIRE(dataset >= 0);
    const hid_t file_space = H5Dget_space(dataset);
    const hsize_t one = 1;
    REQUIRE(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, &index, nullptr, &one, nullptr) >= 0);
    const hid_t memory_space = H5Screate_simple(1, &one, nullptr);
    REQUIRE(H5Dwrite(dataset, memory_type, memory_space, file_space, H5P_DEFAULT, value) >= 0);
    H5Sclose(memory_space);
    H5Sclose(file_space);
    H5Dclose(dataset);
  }

  // Creates the dataset, removing an existing one first; length: its declared
  // length when larger than count (the rest is never written).
  void replace(const std::string& path, hid_t file_type, hid_t memory_type, const void* values,
               std::size_t count, hsize_t declared = 0) {
    if (H5Lexists(file_, path.c_str(), H5P_DEFAULT) > 0) remove(path);
    const hsize_t length = std::max<hsize_t>(count, declared);
    const hid_t space = H5Screate_simple(1, &length, nullptr);
    const hid_t dataset =
        H5Dcreate2(file_, path.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(dataset >= 0);
    if (count > 0)
      REQUIRE(H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) >= 0);
    H5Dclose(dataset);
    H5Sclose(space);
  }

  hid_t file_;
};

// Everything written to stderr while alive (to check that HDF5 prints nothing).
class StderrCapture {
 public:
  explicit StderrCapture(const std::string& path) : path_(path) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int target = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    REQUIRE(saved_ >= 0);
    REQUIRE(target >= 0);
    ::dup2(target, 2);
    ::close(target);
  }
  ~StderrCapture() { restore(); }
  StderrCapture(const StderrCapture&) = delete;
  StderrCapture& operator=(const StderrCapture&) = delete;

  std::string text() {
    restore();
    std::ifstream stream(path_);
    return {std::istreambuf_iterator<char>(stream), std::istreambuf_iterator<char>()};
  }

 private:
  void restore() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    saved_ = -1;
  }
  std::string path_;
  int saved_ = -1;
};

double relative(const nscd::Vector& difference, const nscd::Vector& reference) {
  return difference.norm() / reference.norm();
}

const std::string slider_crank = "FC2D_SliderCrankLagrangian00000.hdf5";
const std::string capsules = "Capsules-i125-1213.hdf5";
const std::string box_stacks = "Box_Stacks-i0122-82-5.hdf5";
const std::string granular_global = "gfc2d_granularflowonwall_00069_00350.hdf5";

}  // namespace

TEST_CASE("every shared FCLIB problem loads with its documented sizes", "[fclib]") {
  struct Expected {
    std::string name;
    FclibKind kind;
    int dimension;
    int contacts;
    double mu;
    long long dofs;      // global: M is dofs x dofs
    long long nonzeros;  // local: nonzeros of W (-1: not documented)
    std::size_t guesses;
  };
  const std::vector<Expected> table = {
      {capsules, FclibKind::local, 3, 286, 0.7, 0, 11772, 1},
      {box_stacks, FclibKind::global, 3, 82, 0.3, 450, -1, 1},
      {"fc2d_granularflowonwall_00667_00000.hdf5", FclibKind::local, 2, 667, 0.5, 0, 3822, 0},
      {granular_global, FclibKind::global, 2, 69, 0.5, 900, -1, 0},
      {slider_crank, FclibKind::local, 2, 2, 0.01, 0, 16, 0},
      {"fc2d_granularflowonwall_02020_00213.hdf5", FclibKind::local, 2, 2020, 0.5, 0, 20616, 0},
  };
  REQUIRE(table.size() == nscd::test::shared_problem_files().size());
  for (const Expected& expected : table) {
    INFO(expected.name);
    const FclibFile file = read_shared(expected.name);
    REQUIRE(file.kind == expected.kind);
    REQUIRE(file.dimension() == expected.dimension);
    REQUIRE(file.contacts() == expected.contacts);
    const long long size = static_cast<long long>(expected.dimension) * expected.contacts;
    const nscd::Vector& mu = file.kind == FclibKind::local ? file.local.mu : file.global.mu;
    REQUIRE(mu.size() == expected.contacts);
    REQUIRE(mu.minCoeff() == Approx(expected.mu));
    REQUIRE(mu.maxCoeff() == Approx(expected.mu));
    if (file.kind == FclibKind::local) {
      REQUIRE(file.local.W.rows() == size);
      REQUIRE(file.local.W.cols() == size);
      REQUIRE(file.local.W.nonZeros() == expected.nonzeros);
      REQUIRE(file.local.q.size() == size);
    } else {
      REQUIRE(file.global.M.rows() == expected.dofs);
      REQUIRE(file.global.M.cols() == expected.dofs);
      REQUIRE(file.global.H.rows() == expected.dofs);
      REQUIRE(file.global.H.cols() == size);
      REQUIRE(file.global.f.size() == expected.dofs);
      REQUIRE(file.global.w.size() == size);
      REQUIRE(file.global.dofs() == expected.dofs);
    }
    REQUIRE(file.solution.has_value());
    REQUIRE(file.solution->r.size() == size);
    REQUIRE(file.solution->u.size() == size);
    REQUIRE(file.solution->v.size() == (file.kind == FclibKind::global ? expected.dofs : 0));
    REQUIRE(file.guesses.size() == expected.guesses);
    for (const nscd::Solution& guess : file.guesses) {
      REQUIRE(guess.r.size() == size);
      REQUIRE(guess.u.size() == size);
      REQUIRE(guess.v.size() == file.solution->v.size());
    }
  }
}

TEST_CASE("info strings of the original FCLIB files", "[fclib]") {
  const FclibFile capsules_file = read_shared(capsules);
  CHECK(capsules_file.local.info.title == "Capsules");
  CHECK_THAT(capsules_file.local.info.description, Contains("Capsules falling on the ground"));
  CHECK(capsules_file.local.info.math_info.empty());
  const FclibFile box = read_shared(box_stacks);
  CHECK(box.global.info.title == "Box_stacks");
  CHECK(box.global.M.nonZeros() == 450);
  CHECK(box.global.H.nonZeros() <= 1284);
}

TEST_CASE("Capsules W is read as compressed rows: the reference solves u = W r + q", "[fclib]") {
  const FclibFile file = read_shared(capsules);
  const nscd::LocalProblem& problem = file.local;
  const nscd::Solution& reference = *file.solution;
  const double residual = relative(problem.W * reference.r + problem.q - reference.u, reference.u);
  CHECK(residual < 1e-6);
  // Read as compressed columns (W^T), the equation fails visibly (about 6e-5).
  const nscd::SparseMatrix transposed = problem.W.transpose();
  const double transposed_residual =
      relative(transposed * reference.r + problem.q - reference.u, reference.u);
  CHECK(transposed_residual > 1e-6);
}

TEST_CASE("global references satisfy M v = H r + f and u = H^T v + w", "[fclib]") {
  for (const std::string& name : {box_stacks, granular_global}) {
    INFO(name);
    const FclibFile file = read_shared(name);
    const nscd::GlobalProblem& problem = file.global;
    const nscd::Solution& reference = *file.solution;
    const nscd::Vector u = problem.H.transpose() * reference.v + problem.w;
    CHECK(relative(u - reference.u, reference.u) < 1e-10);
    const nscd::Vector momentum = problem.M * reference.v - problem.H * reference.r - problem.f;
    CHECK(relative(momentum, problem.f) < 1e-10);
  }
}

TEST_CASE("every shared problem round-trips in all three sparse storages", "[fclib]") {
  const TemporaryDirectory directory;
  for (const std::string& name : nscd::test::shared_problem_files()) {
    const FclibFile original = read_shared(name);
    for (const SparseStorage storage : {SparseStorage::compressed_column,
                                        SparseStorage::compressed_row, SparseStorage::triplet}) {
      INFO(name << " storage " << static_cast<int>(storage));
      const std::string path = directory.file("round_trip.hdf5");
      nscd::write_fclib(path, original, storage);
      require_same_file(original, nscd::read_fclib(path));
    }
  }
  // Atomic writing leaves only the target behind.
  for (const auto& entry : fs::directory_iterator(directory.path()))
    CHECK(entry.path().filename() == "round_trip.hdf5");
}

TEST_CASE("problems without contacts are valid and round-trip", "[fclib]") {
  const TemporaryDirectory directory;
  FclibFile local;
  local.kind = FclibKind::local;
  local.local.dimension = 3;
  local.local.W.resize(0, 0);
  local.local.info.title = "empty";
  local.solution = nscd::Solution{};

  FclibFile global;
  global.kind = FclibKind::global;
  global.global.dimension = 2;
  global.global.M.resize(3, 3);
  global.global.M.setIdentity();
  global.global.H.resize(3, 0);
  global.global.f = nscd::Vector::Ones(3);
  global.solution = nscd::Solution{nscd::Vector(), nscd::Vector(), nscd::Vector::Ones(3)};
  global.guesses = {*global.solution};

  for (const SparseStorage storage :
       {SparseStorage::compressed_column, SparseStorage::compressed_row, SparseStorage::triplet}) {
    for (const FclibFile* file : {&local, &global}) {
      const std::string path = directory.file("empty.hdf5");
      nscd::write_fclib(path, *file, storage);
      const FclibFile back = nscd::read_fclib(path);
      CHECK(back.contacts() == 0);
      require_same_file(*file, back);
    }
  }
}

TEST_CASE("a written file has the layout and dtypes of the originals (h5py)", "[fclib]") {
  if (std::system("/usr/bin/python3 -c 'import h5py' > /dev/null 2>&1") != 0) {
    WARN("/usr/bin/python3 with h5py is not available: layout check skipped");
    return;
  }
  const TemporaryDirectory directory;
  const std::string script = directory.file("layout.py");
  std::ofstream(script) << R"(import sys, h5py
def layout(path):
    found = {}
    def visit(name, item):
        if isinstance(item, h5py.Group):
            found[name] = 'group'
        else:
            kind = item.id.get_type()
            variable = isinstance(kind, h5py.h5t.TypeStringID) and kind.is_variable_str()
            found[name] = (item.dtype.str, item.ndim, variable)
    with h5py.File(path, 'r') as f:
        f.visititems(visit)
    return found
original, written = layout(sys.argv[1]), layout(sys.argv[2])
for name in sorted(set(original) | set(written)):
    if original.get(name) != written.get(name):
        print(name, original.get(name), written.get(name))
sys.exit(0 if original == written else 1)
)";
  // Capsules is stored as CSR and Box_Stacks as triplets: write them the same way.
  for (const auto& [name, storage] : {std::pair{capsules, SparseStorage::compressed_row},
                                      std::pair{box_stacks, SparseStorage::triplet}}) {
    INFO(name);
    const std::string written = directory.file(name);
    nscd::write_fclib(written, read_shared(name), storage);
    const std::string command =
        "/usr/bin/python3 " + script + " " + nscd::test::shared_problem(name) + " " + written;
    CHECK(std::system(command.c_str()) == 0);
  }
}

TEST_CASE("files that are valid but unusual read correctly", "[fclib]") {
  const TemporaryDirectory directory;
  const FclibFile slider = read_shared(slider_crank);

  SECTION("integer datasets stored as int64, title as a variable-length string") {
    const std::string path = directory.file("int64.hdf5");
    nscd::write_fclib(path, slider, SparseStorage::compressed_column);
    REQUIRE(slider.local.W.nonZeros() == 16);  // dense 4 x 4: the arrays below are its structure
    {
      FileMutation mutation(path);
      const std::vector<long long> pointers = {0, 4, 8, 12, 16};
      std::vector<long long> rows;
      for (int column = 0; column < 4; ++column)
        for (long long row = 0; row < 4; ++row) rows.push_back(row);
      mutation.replace_integers("/fclib_local/W/p", pointers, H5T_STD_I64LE);
      mutation.replace_integers("/fclib_local/W/i", rows, H5T_STD_I64BE);
      mutation.replace_integers("/fclib_local/W/m", {4}, H5T_STD_I64LE);
      mutation.replace_integers("/fclib_local/spacedim", {2}, H5T_STD_I64LE);
      mutation.replace_with_variable_string("/fclib_local/info/title", slider.local.info.title);
    }
    require_same_file(slider, nscd::read_fclib(path));
  }

  SECTION("unsorted triplets with duplicates, arrays longer than nz") {
    const std::string path = directory.file("triplets.hdf5");
    nscd::write_fclib(path, slider, SparseStorage::triplet);
    {
      FileMutation mutation(path);
      // Entries (3, 1) = 1, (0, 0) = 2 + 3; the fourth array element is beyond nz.
      mutation.replace_integers("/fclib_local/W/p", {1, 0, 0, 99});
      mutation.replace_integers("/fclib_local/W/i", {3, 0, 0, 99});
      mutation.replace_doubles("/fclib_local/W/x", {1.0, 2.0, 3.0, 99.0});
      mutation.set_integer("/fclib_local/W/nz", 0, 3);
      mutation.set_integer("/fclib_local/W/nzmax", 0, 4);
    }
    const nscd::SparseMatrix W = nscd::read_fclib(path).local.W;
    CHECK(W.nonZeros() == 2);
    CHECK(W.coeff(0, 0) == 5.0);
    CHECK(W.coeff(3, 1) == 1.0);
  }

  SECTION("compressed columns with i and x longer than p[n] (nzmax > entries)") {
    const std::string path = directory.file("nzmax.hdf5");
    nscd::write_fclib(path, slider, SparseStorage::compressed_column);
    {
      FileMutation mutation(path);
      mutation.replace_integers("/fclib_local/W/p", {0, 1, 1, 2, 2});
      mutation.replace_integers("/fclib_local/W/i", {0, 3, 50, 60});
      mutation.replace_doubles("/fclib_local/W/x", {1.5, 2.5, 99.0, 99.0});
      mutation.set_integer("/fclib_local/W/nzmax", 0, 4);
    }
    const nscd::SparseMatrix W = nscd::read_fclib(path).local.W;
    CHECK(W.nonZeros() == 2);
    CHECK(W.coeff(0, 0) == 1.5);
    CHECK(W.coeff(3, 2) == 2.5);
  }

  SECTION("no info group") {
    const std::string path = directory.file("no_info.hdf5");
    nscd::write_fclib(path, slider, SparseStorage::compressed_column);
    FileMutation(path).remove("/fclib_local/info");
    const FclibFile back = nscd::read_fclib(path);
    CHECK(back.local.info.title.empty());
    CHECK(back.local.info.description.empty());
    require_same_matrix(back.local.W, slider.local.W);
  }
}

TEST_CASE("malformed files are rejected with the path and a precise reason", "[fclib]") {
  const TemporaryDirectory directory;
  FclibFile slider = read_shared(slider_crank);  // local, d = 2, nc = 2, W dense 4 x 4
  slider.guesses = {*slider.solution};
  const FclibFile granular = read_shared(granular_global);  // global, d = 2, nc = 69, M 900 x 900

  const std::string csc = directory.file("base_csc.hdf5");
  const std::string csr = directory.file("base_csr.hdf5");
  const std::string triplet = directory.file("base_triplet.hdf5");
  const std::string global = directory.file("base_global.hdf5");
  nscd::write_fclib(csc, slider, SparseStorage::compressed_column);
  nscd::write_fclib(csr, slider, SparseStorage::compressed_row);
  nscd::write_fclib(triplet, slider, SparseStorage::triplet);
  nscd::write_fclib(global, granular, SparseStorage::compressed_column);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    std::string name;
    const std::string& base;
    std::function<void(FileMutation&)> mutate;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"missing q", csc, [](FileMutation& m) { m.remove("/fclib_local/vectors/q"); },
       "/fclib_local/vectors/q: missing dataset"},
      {"missing W/i", csc, [](FileMutation& m) { m.remove("/fclib_local/W/i"); },
       "/fclib_local/W/i: missing dataset"},
      {"missing W group", csc, [](FileMutation& m) { m.remove("/fclib_local/W"); },
       "/fclib_local/W: missing group"},
      {"row index out of range", csc,
       [](FileMutation& m) { m.set_integer("/fclib_local/W/i", 3, 1401); },
       "/fclib_local/W/i: row index 1401 out of range [0, 4)"},
      {"negative row index", csc, [](FileMutation& m) { m.set_integer("/fclib_local/W/i", 0, -1); },
       "/fclib_local/W/i: row index -1 out of range [0, 4) at entry 0"},
      {"NaN in q", csc, [nan](FileMutation& m) { m.set_double("/fclib_local/vectors/q", 1, nan); },
       "/fclib_local/vectors/q: entry 1 is not finite"},
      {"Inf in W", csc, [inf](FileMutation& m) { m.set_double("/fclib_local/W/x", 0, inf); },
       "/fclib_local/W/x: entry 0 is not finite"},
      {"NaN in the solution", csc, [nan](FileMutation& m) { m.set_double("/solution/u", 2, nan); },
       "/solution/u: entry 2 is not finite"},
      {"negative mu", csc,
       [](FileMutation& m) { m.set_double("/fclib_local/vectors/mu", 1, -0.5); },
       "/fclib_local/vectors/mu: negative friction coefficient -0.5 at contact 1"},
      {"spacedim 4", csc, [](FileMutation& m) { m.set_integer("/fclib_local/spacedim", 0, 4); },
       "/fclib_local/spacedim: spacedim is 4, expected 2 or 3"},
      {"spacedim of length 2", csc,
       [](FileMutation& m) {
         m.replace_integers("/fclib_local/spacedim", {2, 2});
       },
       "/fclib_local/spacedim: length 2, expected 1"},
      {"wrong q length", csc,
       [](FileMutation& m) {
         m.replace_doubles("/fclib_local/vectors/q", {1.0, 2.0, 3.0});
       },
       "/fclib_local/vectors/q: length 3, expected 4"},
      {"W not square", csc, [](FileMutation& m) { m.set_integer("/fclib_local/W/n", 0, 3); },
       "/fclib_local/W: 4 x 3, not square"},
      {"W size differs from spacedim * contacts", csc,
       [](FileMutation& m) {
         m.replace_doubles("/fclib_local/vectors/mu", {0.1, 0.1, 0.1});
       },
       "/fclib_local/W: 4 x 4, expected spacedim * contacts = 2 * 3 = 6"},
      {"huge declared m", csc,
       [](FileMutation& m) {
         m.set_integer("/fclib_local/W/m", 0, 2000000000);
         m.set_integer("/fclib_local/W/n", 0, 2000000000);
       },
       "/fclib_local/W/m: size 2000000000 exceeds the limit"},
      {"large declared m (no allocation)", triplet,
       [](FileMutation& m) {
         m.set_integer("/fclib_local/W/m", 0, 500000000);
         m.set_integer("/fclib_local/W/n", 0, 500000000);
       },
       "/fclib_local/W: 500000000 x 500000000, expected spacedim * contacts = 2 * 2 = 4"},
      {"negative size", csc, [](FileMutation& m) { m.set_integer("/fclib_local/W/m", 0, -4); },
       "/fclib_local/W/m: negative size -4"},
      {"CSC p not monotone", csc, [](FileMutation& m) { m.set_integer("/fclib_local/W/p", 2, 3); },
       "/fclib_local/W/p: p is not monotone: p[1] = 4 > p[2] = 3"},
      {"CSC p[0] != 0", csc, [](FileMutation& m) { m.set_integer("/fclib_local/W/p", 0, 1); },
       "/fclib_local/W/p: p[0] = 1, expected 0"},
      {"CSC p[n] beyond nzmax", csc,
       [](FileMutation& m) { m.set_integer("/fclib_local/W/p", 4, 17); },
       "/fclib_local/W/p: p[4] = 17 (the number of entries) exceeds nzmax = 16"},
      {"CSC p[n] beyond the arrays", csc,
       [](FileMutation& m) {
         m.set_integer("/fclib_local/W/p", 4, 17);
         m.set_integer("/fclib_local/W/nzmax", 0, 17);
       },
       "/fclib_local/W/i: length 16, expected at least 17"},
      {"CSC p of wrong length", csc,
       [](FileMutation& m) {
         m.replace_integers("/fclib_local/W/p", {0, 4, 8, 16});
       },
       "/fclib_local/W/p: length 4, expected 5"},
      {"unknown storage code", csc,
       [](FileMutation& m) { m.set_integer("/fclib_local/W/nz", 0, -3); },
       "/fclib_local/W/nz: nz = -3 is not a storage code"},
      {"CSR column index out of range", csr,
       [](FileMutation& m) { m.set_integer("/fclib_local/W/i", 5, 9); },
       "/fclib_local/W/i: column index 9 out of range [0, 4) at entry 5"},
      {"CSR p not monotone", csr, [](FileMutation& m) { m.set_integer("/fclib_local/W/p", 3, 5); },
       "/fclib_local/W/p: p is not monotone: p[2] = 8 > p[3] = 5"},
      {"triplet column index out of range", triplet,
       [](FileMutation& m) { m.set_integer("/fclib_local/W/p", 0, 4); },
       "/fclib_local/W/p: column index 4 out of range [0, 4) at entry 0"},
      {"triplet nzmax below nz", triplet,
       [](FileMutation& m) { m.set_integer("/fclib_local/W/nzmax", 0, 3); },
       "/fclib_local/W/nzmax: nzmax = 3 is less than nz = 16"},
      {"triplet arrays shorter than nz", triplet,
       [](FileMutation& m) { m.replace_doubles("/fclib_local/W/x", std::vector<double>(15, 1.0)); },
       "/fclib_local/W/x: length 15, expected at least 16"},
      {"W/i stored as floating point", csc,
       [](FileMutation& m) { m.replace_doubles("/fclib_local/W/i", std::vector<double>(16, 0.0)); },
       "/fclib_local/W/i: not an integer dataset"},
      {"integers 32 bytes wide", csc,
       [](FileMutation& m) {
         const hid_t wide = H5Tcopy(H5T_STD_I64LE);
         REQUIRE(H5Tset_size(wide, 32) >= 0);
         m.replace_integers("/fclib_local/W/nz", {-1}, wide);
         H5Tclose(wide);
       },
       "/fclib_local/W/nz: numbers of 32 bytes are not supported"},
      {"huge lengths declared by datasets without data", csc,
       [](FileMutation& m) {
         // 2e7 contacts, all zero: a consistent problem of 640 MB from a 13 kB file.
         m.set_integer("/fclib_local/W/m", 0, 40'000'000);
         m.set_integer("/fclib_local/W/n", 0, 40'000'000);
         m.set_integer("/fclib_local/W/nzmax", 0, 0);
         m.replace_with_unwritten("/fclib_local/W/p", 40'000'001, H5T_STD_I32LE);
         m.remove("/solution");
         m.remove("/guesses");
         m.replace_with_unwritten("/fclib_local/vectors/q", 40'000'000);
         m.replace_with_unwritten("/fclib_local/vectors/mu", 20'000'000);
       },
       "/fclib_local/vectors/mu: length 20000000 is impossible in a file of this size"},
      {"mu stored as integers", csc,
       [](FileMutation& m) {
         m.replace_integers("/fclib_local/vectors/mu", {0, 0});
       },
       "/fclib_local/vectors/mu: not a floating-point dataset"},
      {"title not a string", csc,
       [](FileMutation& m) { m.replace_doubles("/fclib_local/info/title", {1.0}); },
       "/fclib_local/info/title: not a string dataset"},
      {"rolling friction group", csc, [](FileMutation& m) { m.add_group("/fclib_global_rolling"); },
       "/fclib_global_rolling: rolling friction is not supported"},
      {"unsupported V block", csc, [](FileMutation& m) { m.add_group("/fclib_local/V"); },
       "/fclib_local/V: optional FCLIB block V is not supported"},
      {"no problem group", csc, [](FileMutation& m) { m.remove("/fclib_local"); },
       "neither /fclib_local nor /fclib_global found"},
      {"both problem groups", csc, [](FileMutation& m) { m.add_group("/fclib_global"); },
       "both /fclib_local and /fclib_global are present"},
      {"solution r of wrong length", csc,
       [](FileMutation& m) {
         m.replace_doubles("/solution/r", {0.0, 0.0, 0.0});
       },
       "/solution/r: length 3, expected 4"},
      {"v in a local solution", csc,
       [](FileMutation& m) { m.replace_doubles("/solution/v", {0.0}); },
       "/solution/v: velocities v in the solution of a local problem"},
      {"missing guess group", csc,
       [](FileMutation& m) { m.set_integer("/guesses/number_of_guesses", 0, 2); },
       "/guesses/2: missing group"},
      {"negative number of guesses", csc,
       [](FileMutation& m) { m.set_integer("/guesses/number_of_guesses", 0, -1); },
       "/guesses/number_of_guesses: negative size -1"},
      {"guess u of wrong length", csc,
       [](FileMutation& m) { m.replace_doubles("/guesses/1/u", {0.0}); },
       "/guesses/1/u: length 1, expected 4"},
      {"H rows differ from M", global,
       [](FileMutation& m) { m.set_integer("/fclib_global/H/m", 0, 899); },
       "/fclib_global/H: 899 rows, expected 900 (the size of M)"},
      {"H columns differ from d * nc", global,
       [](FileMutation& m) { m.set_integer("/fclib_global/H/n", 0, 137); },
       "/fclib_global/H: 137 columns, expected spacedim * contacts = 2 * 69 = 138"},
      {"M not square", global, [](FileMutation& m) { m.set_integer("/fclib_global/M/n", 0, 899); },
       "/fclib_global/M: 900 x 899, not square"},
      {"f of wrong length", global,
       [](FileMutation& m) {
         m.replace_doubles("/fclib_global/vectors/f", std::vector<double>(899, 0.0));
       },
       "/fclib_global/vectors/f: length 899, expected 900"},
      {"w of wrong length", global,
       [](FileMutation& m) {
         m.replace_doubles("/fclib_global/vectors/w", std::vector<double>(137, 0.0));
       },
       "/fclib_global/vectors/w: length 137, expected 138"},
      {"NaN in H", global, [nan](FileMutation& m) { m.set_double("/fclib_global/H/x", 7, nan); },
       "/fclib_global/H/x: entry 7 is not finite"},
      {"global solution without v", global, [](FileMutation& m) { m.remove("/solution/v"); },
       "/solution/v: missing dataset"},
      {"unsupported G block", global, [](FileMutation& m) { m.add_group("/fclib_global/G"); },
       "/fclib_global/G: optional FCLIB block G is not supported"},
  };

  StderrCapture stderr_capture(directory.file("stderr.txt"));
  int index = 0;
  for (const Case& c : cases) {
    INFO(c.name);
    const std::string path = directory.file("case_" + std::to_string(index++) + ".hdf5");
    fs::copy_file(c.base, path);
    {
      FileMutation mutation(path);
      c.mutate(mutation);
    }
    CHECK_THROWS_AS(nscd::read_fclib(path), FclibError);
    CHECK_THROWS_WITH(nscd::read_fclib(path),
                      Contains(path + ": " + c.expected) && !Contains("\n"));
  }

  // HDF5's own error printing stays off during reads and is restored afterwards.
  CHECK(stderr_capture.text().empty());
  H5E_auto2_t handler = nullptr;
  void* data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &handler, &data);
  CHECK(handler != nullptr);
}

TEST_CASE("a file image in memory reads like the file, with the same checks", "[fclib]") {
  const auto bytes_of = [](const std::string& path) {
    std::ifstream stream(path, std::ios::binary);
    return std::string{std::istreambuf_iterator<char>(stream), std::istreambuf_iterator<char>()};
  };
  for (const std::string& name : {slider_crank, box_stacks}) {
    INFO(name);
    const std::string bytes = bytes_of(nscd::test::shared_problem(name));
    require_same_file(read_shared(name), nscd::read_fclib_image(bytes.data(), bytes.size()));
    // The image is copied: the buffer may go away (twice from the same bytes works).
    require_same_file(read_shared(name), nscd::read_fclib_image(bytes.data(), bytes.size()));
  }

  const TemporaryDirectory directory;
  StderrCapture stderr_capture(directory.file("stderr.txt"));
  const std::string csc = directory.file("good.hdf5");
  nscd::write_fclib(csc, read_shared(slider_crank));
  const std::string good = bytes_of(csc);
  {
    FileMutation(csc).set_integer("/fclib_local/W/i", 3, 1401);
  }
  const std::string bad_index = bytes_of(csc);
  const std::string text = "this is not an HDF5 file\n";
  for (const auto& [bytes, expected] :
       {std::pair{bad_index, std::string("<memory image>: /fclib_local/W/i: row index 1401")},
        std::pair{good.substr(0, good.size() / 2),
                  std::string("<memory image>: cannot open the HDF5 file")},
        std::pair{text, std::string("<memory image>: not an HDF5 file (no HDF5 signature)")},
        std::pair{std::string(), std::string("<memory image>: not an HDF5 file")}}) {
    CHECK_THROWS_AS(nscd::read_fclib_image(bytes.data(), bytes.size()), FclibError);
    CHECK_THROWS_WITH(nscd::read_fclib_image(bytes.data(), bytes.size()),
                      Contains(expected) && !Contains("\n"));
  }
  CHECK_THROWS_WITH(nscd::read_fclib_image(text.data(), text.size(), "upload.h5"),
                    Contains("upload.h5: not an HDF5 file"));
  CHECK(stderr_capture.text().empty());
}

TEST_CASE("files that are not FCLIB problems are rejected", "[fclib]") {
  const TemporaryDirectory directory;
  const std::string csc = directory.file("good.hdf5");
  nscd::write_fclib(csc, read_shared(slider_crank));
  StderrCapture stderr_capture(directory.file("stderr.txt"));
  const std::string truncated = directory.file("truncated.hdf5");
  {
    std::ifstream source(csc, std::ios::binary);
    const std::string bytes{std::istreambuf_iterator<char>(source),
                            std::istreambuf_iterator<char>()};
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  const std::string text = directory.file("text.hdf5");
  std::ofstream(text) << "this is not an HDF5 file\n";
  const std::string missing = directory.file("does_not_exist.hdf5");
  const std::string folder = directory.file("folder.hdf5");
  fs::create_directory(folder);

  for (const auto& [path, expected] :
       {std::pair{truncated, std::string("cannot open the HDF5 file")},
        std::pair{text, std::string("not an HDF5 file")},
        std::pair{missing, std::string("no such file")},
        std::pair{folder, std::string("not a regular file")}}) {
    INFO(path);
    CHECK_THROWS_AS(nscd::read_fclib(path), FclibError);
    CHECK_THROWS_WITH(nscd::read_fclib(path), Contains(path + ": ") && Contains(expected));
  }

  CHECK(stderr_capture.text().empty());
}

TEST_CASE("write_fclib rejects bad problems and leaves no file behind", "[fclib]") {
  const TemporaryDirectory directory;
  const FclibFile slider = read_shared(slider_crank);
  const std::string path = directory.file("out.hdf5");

  SECTION("a failed write keeps the previous file and leaves no temporary") {
    nscd::write_fclib(path, slider);
    FclibFile wrong = slider;
    wrong.local.q.resize(3);
    CHECK_THROWS_WITH(nscd::write_fclib(path, wrong),
                      Contains(path + ": /fclib_local/vectors/q: length 3, expected 4"));
    wrong = slider;
    wrong.local.mu[0] = -1.0;
    CHECK_THROWS_WITH(nscd::write_fclib(path, wrong), Contains("negative friction coefficient"));
    wrong = slider;
    wrong.solution->v = nscd::Vector::Zero(2);
    CHECK_THROWS_WITH(nscd::write_fclib(path, wrong), Contains("/solution/v: velocities v"));
    wrong = slider;
    wrong.local.dimension = 4;
    CHECK_THROWS_AS(nscd::write_fclib(path, wrong), FclibError);
    require_same_file(slider, nscd::read_fclib(path));
    for (const auto& entry : fs::directory_iterator(directory.path()))
      CHECK(entry.path().filename() == "out.hdf5");
  }

  SECTION("a folder that does not exist") {
    const std::string nowhere = directory.file("no/such/folder/out.hdf5");
    CHECK_THROWS_AS(nscd::write_fclib(nowhere, slider), FclibError);
    CHECK_THROWS_WITH(nscd::write_fclib(nowhere, slider),
                      Contains(nowhere + ": cannot create the temporary file"));
  }
}
