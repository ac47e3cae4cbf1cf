#pragma once
// Small command-line toolkit shared by the nscd subcommands: a parser that knows
// every option it accepts (unknown ones are errors), typed getters that check
// ranges and name the option, and atomic text output. Bad input is a UsageError
// (one line; the CLI prints it and exits with code 2).

#include "solvers/report.hpp"

#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace nscd::cli {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;      // without the leading "--"
  bool takes_value;      // false: a flag
  std::string help;      // one line, shown by --help
  std::string value_name = "VALUE";
};

class Arguments {
 public:
  // Parses argv[first..argc); throws UsageError naming an unknown option, a missing value
  // or a repeated option.
  Arguments(int argc, char** argv, int first, const std::vector<OptionSpec>& specs);

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  const std::vector<std::string>& positional() const { return positional_; }
  std::string text(const std::string& name, const std::string& fallback) const;
  double real(const std::string& name, double fallback) const;        // any finite number
  double positive(const std::string& name, double fallback) const;    // > 0
  int integer(const std::string& name, int fallback, int min_value) const;
  std::vector<std::string> list(const std::string& name, const std::string& fallback) const;  // comma-separated

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

std::string help_text(const std::vector<OptionSpec>& specs);

// Parses a number, or throws UsageError("option --NAME: ... ").
double parse_real(const std::string& option, const std::string& text);

// A number as the help texts show it: the shortest form of the default stream (0.0001, 1e-08).
std::string number(double x);

// Writes text to path atomically (temporary file in the same folder, then rename).
// Throws UsageError naming the path when it cannot be written.
void write_text_atomically(const std::string& path, const std::string& text);

// Throws UsageError when the folder of `path` does not exist or is not writable.
void check_writable(const std::string& path, const std::string& option);
// For an output folder: it exists and is writable, or its parent does and is (it
// can be created). Throws UsageError naming the option otherwise.
void check_output_folder(const std::string& path, const std::string& option);

// A solver's history as CSV: iteration,seconds,error (the `--history` and bench files).
std::string history_csv(const SolverReport& report);

// Runs `read` (a file reader built on libhdf5) with a guard for the inputs on which
// libhdf5 1.10 itself crashes or hangs (found by fuzzing: tests/fuzz/libhdf5/): a
// SIGSEGV, SIGBUS, SIGFPE or SIGILL during the read, or a read longer than
// `timeout_seconds`, prints "nscd: PATH: libhdf5 failed reading this file (...)" on
// one line and exits with code 2, instead of a core dump or a hang. The process-wide
// handlers and the alarm are restored afterwards. For the CLI's edges only: a library
// never installs signal handlers.
void guard_hdf5_read(const std::string& path, const std::function<void()>& read, unsigned timeout_seconds = 120);

// Minimal JSON object writer for one-line reports.
class JsonLine {
 public:
  JsonLine& add(const std::string& key, const std::string& value);
  JsonLine& add(const std::string& key, const char* value) { return add(key, std::string(value)); }
  JsonLine& add(const std::string& key, double value);
  JsonLine& add(const std::string& key, int value);
  JsonLine& add(const std::string& key, bool value);
  std::string str() const { return "{" + body_ + "}"; }

 private:
  void key(const std::string& k);
  std::string body_;
};

std::string json_escape(const std::string& s);

}  // namespace nscd::cli
