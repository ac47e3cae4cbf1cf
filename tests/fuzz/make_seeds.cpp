// Writes the seed corpus of fuzz_fclib_reader: tiny valid FCLIB files of every
// kind and storage, written with nscd's own writer (write_fclib), a few valid but
// unusual ones, and a few malformed ones (changed with the HDF5 C API after
// writing, as tests/formulation/test_fclib.cpp does). Built only with NSCD_FUZZ.
//
//   fclib_fuzz_seeds FOLDER     (scripts/fuzz --seeds runs it into tests/fuzz/corpus/fclib)

#include "formulation/fclib.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nscd::FclibFile;
using nscd::FclibKind;
using nscd::SparseStorage;

void require(bool condition, const std::string& what) {
  if (!condition) throw std::runtime_error("fclib_fuzz_seeds: " + what);
}

// A small matrix from (row, column, value) entries.
nscd::SparseMatrix matrix(int rows, int cols, const std::vector<Eigen::Triplet<double>>& entries) {
  nscd::SparseMatrix result(rows, cols);
  result.setFromTriplets(entries.begin(), entries.end());
  return result;
}

nscd::Vector vector(std::initializer_list<double> values) {
  nscd::Vector result(static_cast<Eigen::Index>(values.size()));
  Eigen::Index k = 0;
  for (const double value : values) result[k++] = value;
  return result;
}

// Local, d = 2, two contacts: W 4 x 4 with a zero block, a solution.
FclibFile local_2d() {
  FclibFile file;
  file.kind = FclibKind::local;
  file.local.dimension = 2;
  file.local.W = matrix(4, 4, {{0, 0, 2.0}, {1, 1, 1.5}, {0, 2, -0.5}, {2, 0, -0.5}, {2, 2, 2.0},
                               {3, 3, 1.0}, {1, 3, 0.25}});
  file.local.q = vector({-1.0, 0.5, -0.25, 0.0});
  file.local.mu = vector({0.3, 0.5});
  file.solution = nscd::Solution{vector({0.5, -0.15, 0.125, 0.0}), vector({0.0, 0.3, 0.0, 0.0}),
                                 nscd::Vector()};
  return file;
}

// Local, d = 3, one contact: W 3 x 3 dense; info strings and one guess.
FclibFile local_3d() {
  FclibFile file;
  file.kind = FclibKind::local;
  file.local.dimension = 3;
  file.local.W = matrix(3, 3, {{0, 0, 1.0}, {1, 1, 2.0}, {2, 2, 2.0}, {0, 1, 0.1}, {1, 0, 0.1}});
  file.local.q = vector({-1.0, 0.2, 0.1});
  file.local.mu = vector({0.7});
  file.local.info = {"seed", "a one-contact 3D problem", "u = W r + q"};
  file.guesses = {nscd::Solution{nscd::Vector::Zero(3), vector({-1.0, 0.2, 0.1}), nscd::Vector()}};
  return file;
}

// Global, d = 2 or 3: three degrees of freedom, one contact; a solution with v.
FclibFile global(int dimension) {
  FclibFile file;
  file.kind = FclibKind::global;
  file.global.dimension = dimension;
  file.global.M = matrix(3, 3, {{0, 0, 1.0}, {1, 1, 2.0}, {2, 2, 0.5}});
  std::vector<Eigen::Triplet<double>> h = {{0, 0, 1.0}, {1, 1, 1.0}, {2, 0, -0.5}};
  if (dimension == 3) h.emplace_back(2, 2, 1.0);
  file.global.H = matrix(3, dimension, h);
  file.global.f = vector({-1.0, 0.0, 0.25});
  file.global.w = nscd::Vector::Zero(dimension);
  file.global.mu = vector({0.4});
  file.solution = nscd::Solution{nscd::Vector::Zero(dimension), nscd::Vector::Zero(dimension),
                                 vector({-1.0, 0.0, 0.5})};
  return file;
}

// No contacts at all (valid).
FclibFile empty_local() {
  FclibFile file;
  file.kind = FclibKind::local;
  file.local.dimension = 2;
  file.local.W.resize(0, 0);
  return file;
}

FclibFile empty_global() {
  FclibFile file;
  file.kind = FclibKind::global;
  file.global.dimension = 3;
  file.global.M = matrix(2, 2, {{0, 0, 1.0}, {1, 1, 1.0}});
  file.global.H.resize(2, 0);
  file.global.f = vector({1.0, -1.0});
  return file;
}

// Changes a written file with the HDF5 C API (to make unusual and malformed seeds).
class Mutation {
 public:
  explicit Mutation(const std::string& path)
      : file_(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {
    require(file_ >= 0, "cannot open " + path);
  }
  ~Mutation() { H5Fclose(file_); }
  Mutation(const Mutation&) = delete;
  Mutation& operator=(const Mutation&) = delete;

  void remove(const std::string& path) {
    require(H5Ldelete(file_, path.c_str(), H5P_DEFAULT) >= 0, "cannot remove " + path);
  }
  void add_group(const std::string& path) {
    const hid_t group = H5Gcreate2(file_, path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    require(group >= 0, "cannot create " + path);
    H5Gclose(group);
  }
  void set_integer(const std::string& path, hsize_t index, long long value) {
    set_element(path, index, H5T_NATIVE_LLONG, &value);
  }
  void set_double(const std::string& path, hsize_t index, double value) {
    set_element(path, index, H5T_NATIVE_DOUBLE, &value);
  }
  void replace_integers(const std::string& path, const std::vector<long long>& values,
                        hid_t file_type = H5T_STD_I32LE) {
    replace(path, file_type, H5T_NATIVE_LLONG, values.data(), values.size());
  }
  void replace_doubles(const std::string& path, const std::vector<double>& values) {
    replace(path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values.data(), values.size());
  }
  void replace_with_variable_string(const std::string& path, const std::string& text) {
    if (H5Lexists(file_, path.c_str(), H5P_DEFAULT) > 0) remove(path);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t dataset =
        H5Dcreate2(file_, path.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    require(dataset >= 0, "cannot create " + path);
    const char* data = text.c_str();
    require(H5Dwrite(dataset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &data) >= 0,
            "cannot write " + path);
    H5Dclose(dataset);
    H5Sclose(space);
    H5Tclose(type);
  }

 private:
  void set_element(const std::string& path, hsize_t index, hid_t memory_type, const void* value) {
    const hid_t dataset = H5Dopen2(file_, path.c_str(), H5P_DEFAULT);
    require(dataset >= 0, "cannot open " + path);
    const hid_t file_space = H5Dget_space(dataset);
    const hsize_t one = 1;
    H5Sselect_hyperslab(file_space, H5S_SELECT_SET, &index, nullptr, &one, nullptr);
    const hid_t memory_space = H5Screate_simple(1, &one, nullptr);
    require(H5Dwrite(dataset, memory_type, memory_space, file_space, H5P_DEFAULT, value) >= 0,
            "cannot write " + path);
    H5Sclose(memory_space);
    H5Sclose(file_space);
    H5Dclose(dataset);
  }
  void replace(const std::string& path, hid_t file_type, hid_t memory_type, const void* values,
               std::size_t count) {
    if (H5Lexists(file_, path.c_str(), H5P_DEFAULT) > 0) remove(path);
    const hsize_t length = count;
    const hid_t space = H5Screate_simple(1, &length, nullptr);
    const hid_t dataset =
        H5Dcreate2(file_, path.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    require(dataset >= 0, "cannot create " + path);
    if (count > 0)
      require(H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) >= 0,
              "cannot write " + path);
    H5Dclose(dataset);
    H5Sclose(space);
  }

  hid_t file_;
};

std::string read_bytes(const std::string& path) {
  std::ifstream stream(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(stream), std::istreambuf_iterator<char>()};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fclib_fuzz_seeds FOLDER\n");
    return 2;
  }
  try {
    const fs::path folder = argv[1];
    fs::create_directories(folder);
    const auto path = [&](const std::string& name) { return (folder / (name + ".h5")).string(); };
    const std::vector<std::pair<std::string, SparseStorage>> storages = {
        {"csc", SparseStorage::compressed_column},
        {"csr", SparseStorage::compressed_row},
        {"triplet", SparseStorage::triplet}};

    // Valid: each kind in each storage; files without contacts.
    for (const auto& [suffix, storage] : storages) {
      nscd::write_fclib(path("local2d_" + suffix), local_2d(), storage);
      nscd::write_fclib(path("local3d_" + suffix), local_3d(), storage);
      nscd::write_fclib(path("global2d_" + suffix), global(2), storage);
      nscd::write_fclib(path("global3d_" + suffix), global(3), storage);
    }
    nscd::write_fclib(path("empty_local"), empty_local());
    nscd::write_fclib(path("empty_global"), empty_global(), SparseStorage::triplet);

    // Valid but unusual: int64 integers, a variable-length title, triplets with
    // duplicates and arrays longer than nz, no info group.
    {
      const std::string name = path("unusual_int64_vlen");
      nscd::write_fclib(name, local_3d(), SparseStorage::compressed_column);
      Mutation m(name);
      m.replace_integers("/fclib_local/spacedim", {3}, H5T_STD_I64LE);
      m.replace_integers("/fclib_local/W/m", {3}, H5T_STD_I64BE);
      m.replace_with_variable_string("/fclib_local/info/title", "variable-length title");
    }
    {
      const std::string name = path("unusual_triplet_duplicates");
      nscd::write_fclib(name, local_2d(), SparseStorage::triplet);
      Mutation m(name);
      m.replace_integers("/fclib_local/W/p", {1, 0, 0, 3, 99});
      m.replace_integers("/fclib_local/W/i", {3, 0, 0, 3, 99});
      m.replace_doubles("/fclib_local/W/x", {1.0, 2.0, 3.0, 4.0, 99.0});
      m.set_integer("/fclib_local/W/nz", 0, 4);
      m.set_integer("/fclib_local/W/nzmax", 0, 5);
      m.remove("/solution");
    }

    // Malformed: each rejected by a different check.
    using Change = std::function<void(Mutation&)>;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::vector<std::tuple<std::string, FclibFile, SparseStorage, Change>> malformed = {
        {"bad_row_index", local_2d(), SparseStorage::compressed_column,
         [](Mutation& m) { m.set_integer("/fclib_local/W/i", 1, 7); }},
        {"bad_pointers", local_2d(), SparseStorage::compressed_row,
         [](Mutation& m) { m.set_integer("/fclib_local/W/p", 2, 0); }},
        {"bad_storage_code", global(2), SparseStorage::compressed_column,
         [](Mutation& m) { m.set_integer("/fclib_global/H/nz", 0, -3); }},
        {"bad_nan_q", local_3d(), SparseStorage::triplet,
         [nan](Mutation& m) { m.set_double("/fclib_local/vectors/q", 1, nan); }},
        {"bad_negative_mu", global(3), SparseStorage::triplet,
         [](Mutation& m) { m.set_double("/fclib_global/vectors/mu", 0, -1.0); }},
        {"bad_spacedim", local_2d(), SparseStorage::compressed_column,
         [](Mutation& m) { m.set_integer("/fclib_local/spacedim", 0, 4); }},
        {"bad_missing_f", global(2), SparseStorage::compressed_row,
         [](Mutation& m) { m.remove("/fclib_global/vectors/f"); }},
        {"bad_h_rows", global(2), SparseStorage::triplet,
         [](Mutation& m) { m.set_integer("/fclib_global/H/m", 0, 2); }},
        {"bad_huge_size", local_2d(), SparseStorage::triplet,
         [](Mutation& m) {
           m.set_integer("/fclib_local/W/m", 0, 2000000000);
           m.set_integer("/fclib_local/W/n", 0, 2000000000);
         }},
        {"bad_both_groups", local_2d(), SparseStorage::compressed_column,
         [](Mutation& m) { m.add_group("/fclib_global"); }},
        {"bad_rolling", local_3d(), SparseStorage::compressed_column,
         [](Mutation& m) { m.add_group("/fclib_rolling_local"); }},
        {"bad_title_type", local_3d(), SparseStorage::compressed_row,
         [](Mutation& m) { m.replace_doubles("/fclib_local/info/title", {1.0}); }},
        {"bad_guess_count", local_3d(), SparseStorage::compressed_column,
         [](Mutation& m) { m.set_integer("/guesses/number_of_guesses", 0, 3); }},
        {"bad_local_v", local_2d(), SparseStorage::compressed_column,
         [](Mutation& m) { m.replace_doubles("/solution/v", {0.0}); }},
    };
    for (const auto& [name, file, storage, change] : malformed) {
      nscd::write_fclib(path(name), file, storage);
      Mutation m(path(name));
      change(m);
    }

    // Not HDF5 at all, and a truncated file.
    std::ofstream(path("bad_not_hdf5"), std::ios::binary) << "this is not an HDF5 file\n";
    const std::string whole = read_bytes(path("local2d_csc"));
    std::ofstream(path("bad_truncated"), std::ios::binary) << whole.substr(0, whole.size() / 2);

    // Each seed is accepted or rejected as intended.
    int count = 0;
    for (const auto& entry : fs::directory_iterator(folder)) {
      const std::string name = entry.path().stem().string();
      bool accepted = true;
      try {
        nscd::read_fclib(entry.path().string());
      } catch (const nscd::FclibError&) {
        accepted = false;
      }
      require(accepted == (name.rfind("bad_", 0) != 0),
              name + (accepted ? " was accepted" : " was rejected"));
      ++count;
    }
    std::printf("fclib_fuzz_seeds: %d seeds in %s\n", count, folder.string().c_str());
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s\n", error.what());
    return 1;
  }
  return 0;
}
