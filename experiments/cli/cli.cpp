#include "experiments/cli/cli.hpp"
#include "formulation/temporary_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <csignal>
#include <unistd.h>

#include <vector>

namespace nscd::cli {

Arguments::Arguments(int argc, char** argv, int first, const std::vector<OptionSpec>& specs) {
  for (int k = first; k < argc; ++k) {
    std::string arg = argv[k];
    if (arg.rfind("--", 0) != 0 || arg == "--") {
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2), value;
    bool inline_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const OptionSpec* spec = nullptr;
    for (const auto& s : specs)
      if (s.name == name) spec = &s;
    if (!spec) throw UsageError("unknown option --" + name + " (see --help)");
    if (values_.count(name)) throw UsageError("option --" + name + " given twice");
    if (spec->takes_value) {
      if (!inline_value) {
        if (k + 1 >= argc) throw UsageError("option --" + name + " needs a value");
        value = argv[++k];
      }
    } else if (inline_value) {
      throw UsageError("option --" + name + " takes no value");
    }
    values_[name] = value;
  }
}

std::string Arguments::text(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

std::string number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

double parse_real(const std::string& option, const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (text.empty() || end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw UsageError("option --" + option + ": '" + text + "' is not a finite number");
  return v;
}

double Arguments::real(const std::string& name, double fallback) const {
  return has(name) ? parse_real(name, text(name, "")) : fallback;
}

double Arguments::positive(const std::string& name, double fallback) const {
  const double v = real(name, fallback);
  if (!(v > 0.0)) throw UsageError("option --" + name + ": must be > 0 (got " + text(name, "") + ")");
  return v;
}

int Arguments::integer(const std::string& name, int fallback, int min_value) const {
  if (!has(name)) return fallback;
  const std::string t = text(name, "");
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(t.c_str(), &end, 10);
  if (t.empty() || *end != '\0' || errno == ERANGE || v > 2147483647L || v < -2147483647L)
    throw UsageError("option --" + name + ": '" + t + "' is not an integer");
  if (v < min_value)
    throw UsageError("option --" + name + ": must be >= " + std::to_string(min_value) + " (got " + t + ")");
  return static_cast<int>(v);
}

std::vector<std::string> Arguments::list(const std::string& name, const std::string& fallback) const {
  std::vector<std::string> out;
  std::stringstream ss(text(name, fallback));
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  if (out.empty()) throw UsageError("option --" + name + ": empty list");
  return out;
}

std::string help_text(const std::vector<OptionSpec>& specs) {
  std::ostringstream out;
  for (const auto& s : specs) {
    std::string left = "  --" + s.name + (s.takes_value ? " " + s.value_name : "");
    out << left;
    for (std::size_t k = left.size(); k < 28; ++k) out << ' ';
    out << ' ' << s.help << '\n';
  }
  return out.str();
}

void check_writable(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  fs::path p(path);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw UsageError("option --" + option + ": folder '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    throw UsageError("option --" + option + ": folder '" + dir.string() + "' is not writable");
  if (fs::is_directory(p, ec)) throw UsageError("option --" + option + ": '" + path + "' is a folder");
}

void check_output_folder(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty()) throw UsageError("option --" + option + ": empty path");
  if (fs::exists(path, ec)) {
    if (!fs::is_directory(path, ec)) throw UsageError("option --" + option + ": '" + path + "' is not a folder");
    if (::access(path.c_str(), W_OK) != 0) throw UsageError("option --" + option + ": folder '" + path + "' is not writable");
    return;
  }
  fs::path p(path);
  check_writable(p.lexically_normal().string(), option);
}

void write_text_atomically(const std::string& path, const std::string& text) {
  nscd::write_text_atomically<UsageError>(path, text);
}

std::string history_csv(const SolverReport& report) {
  std::ostringstream out;
  out.precision(12);
  out << "iteration,seconds,error\n";
  for (const auto& h : report.history) out << h.iteration << ',' << h.seconds << ',' << h.error << '\n';
  return out.str();
}

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

void JsonLine::key(const std::string& k) {
  if (!body_.empty()) body_ += ", ";
  body_ += '"';
  body_ += json_escape(k);
  body_ += "\": ";
}
JsonLine& JsonLine::add(const std::string& k, const std::string& value) {
  key(k);
  body_ += '"';
  body_ += json_escape(value);
  body_ += '"';
  return *this;
}
JsonLine& JsonLine::add(const std::string& k, double value) {
  key(k);
  if (!std::isfinite(value)) {
    body_ += "null";
  } else {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.12g", value);
    body_ += buf;
  }
  return *this;
}
JsonLine& JsonLine::add(const std::string& k, int value) {
  key(k);
  body_ += std::to_string(value);
  return *this;
}
JsonLine& JsonLine::add(const std::string& k, bool value) {
  key(k);
  body_ += value ? "true" : "false";
  return *this;
}

// ------------------------------------------------------------ guard_hdf5_read
namespace {

// The message the handlers print: prepared before the read (async-signal-safe use only:
// write(2) and _exit(2) in the handler).
char g_guard_crash[1024];
char g_guard_timeout[1024];
std::size_t g_guard_crash_length = 0, g_guard_timeout_length = 0;

extern "C" void guard_crash_handler(int) {
  if (write(STDERR_FILENO, g_guard_crash, g_guard_crash_length) < 0) {}
  _exit(2);
}
extern "C" void guard_timeout_handler(int) {
  if (write(STDERR_FILENO, g_guard_timeout, g_guard_timeout_length) < 0) {}
  _exit(2);
}

std::size_t prepare(char* buffer, std::size_t size, const std::string& text) {
  const std::size_t n = std::min(text.size(), size - 1);
  std::memcpy(buffer, text.data(), n);
  buffer[n] = '\0';
  return n;
}

}  // namespace

void guard_hdf5_read(const std::string& path, const std::function<void()>& read, unsigned timeout_seconds) {
  g_guard_crash_length = prepare(g_guard_crash, sizeof g_guard_crash,
                                 "nscd: " + path + ": libhdf5 failed reading this file (it crashed: corrupt HDF5 structures)\n");
  g_guard_timeout_length =
      prepare(g_guard_timeout, sizeof g_guard_timeout,
              "nscd: " + path + ": libhdf5 failed reading this file (no answer in " + std::to_string(timeout_seconds) +
                  " s: corrupt HDF5 structures)\n");
  // An alternate stack, so that a fault from a stack overflow still reaches the handler.
  static std::vector<char> alternate(1 << 16);
  stack_t stack{};
  stack.ss_sp = alternate.data();
  stack.ss_size = alternate.size();
  stack_t old_stack{};
  sigaltstack(&stack, &old_stack);
  struct sigaction crash{}, timeout{}, old[5];
  crash.sa_handler = guard_crash_handler;
  crash.sa_flags = SA_ONSTACK | SA_RESETHAND;
  sigemptyset(&crash.sa_mask);
  timeout.sa_handler = guard_timeout_handler;
  timeout.sa_flags = SA_ONSTACK | SA_RESETHAND;
  sigemptyset(&timeout.sa_mask);
  const int crash_signals[4] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL};
  for (int k = 0; k < 4; ++k) sigaction(crash_signals[k], &crash, &old[k]);
  sigaction(SIGALRM, &timeout, &old[4]);
  const unsigned old_alarm = alarm(timeout_seconds);
  auto restore = [&] {
    alarm(old_alarm);
    for (int k = 0; k < 4; ++k) sigaction(crash_signals[k], &old[k], nullptr);
    sigaction(SIGALRM, &old[4], nullptr);
    sigaltstack(&old_stack, nullptr);
  };
  try {
    read();
  } catch (...) {
    restore();
    throw;
  }
  restore();
}

}  // namespace nscd::cli
