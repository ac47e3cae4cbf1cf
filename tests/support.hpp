#pragma once
// Shared helpers for the test suite.
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace nscd::test {

// Folder of the FCLIB problems the tests share (data/fclib in the repository; provenance in
// data/fclib/README.md).
inline std::string shared_problems() { return NSCD_FCLIB_PROBLEMS; }

// Those problem files, by name.
inline std::vector<std::string> shared_problem_files() {
  return {"Capsules-i125-1213.hdf5",
          "Box_Stacks-i0122-82-5.hdf5",
          "fc2d_granularflowonwall_00667_00000.hdf5",
          "gfc2d_granularflowonwall_00069_00350.hdf5",
          "FC2D_SliderCrankLagrangian00000.hdf5",
          "fc2d_granularflowonwall_02020_00213.hdf5"};
}

inline std::string shared_problem(const std::string& name) { return shared_problems() + "/" + name; }

}  // namespace nscd::test

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

namespace nscd::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs a shell command, capturing its output and exit code.
inline CommandResult run_command(const std::string& command) {
  CommandResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  while (std::size_t n = std::fread(buffer.data(), 1, buffer.size(), pipe)) result.output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

#ifdef NSCD_BINARY_DIR
inline std::string nscd_binary() { return std::string(NSCD_BINARY_DIR) + "/nscd"; }
#endif
#ifdef NSCD_SOURCE_DIR
inline std::string source_dir() { return NSCD_SOURCE_DIR; }
#endif

// A file's whole content ("" when it cannot be read).
inline std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The comma-separated fields of every line of a file (header included; no quoting, as in
// nscd's CSV files).
inline std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields;
    std::stringstream cells(line);
    for (std::string field; std::getline(cells, field, ',');) fields.push_back(field);
    rows.push_back(fields);
  }
  return rows;
}

// A fresh temporary folder, removed at the end of the scope.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("nscd-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
  static int& counter() {
    static int c = 0;
    return c;
  }
};

}  // namespace nscd::test
