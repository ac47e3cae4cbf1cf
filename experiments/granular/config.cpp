#include "experiments/granular/config.hpp"

#include "experiments/granular/input_error.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace nscd {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool valid_key(const std::string& k) {
  if (k.empty()) return false;
  for (char c : k)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

}  // namespace

void Config::parse(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string where = source + ":" + std::to_string(number) + ": ";
    std::string body = line;
    // Strip a comment that is not inside a string.
    bool in_string = false;
    for (std::size_t k = 0; k < body.size(); ++k) {
      if (body[k] == '"') in_string = !in_string;
      if (body[k] == '#' && !in_string) {
        body = body.substr(0, k);
        break;
      }
    }
    body = trim(body);
    if (body.empty()) continue;
    if (body.front() == '[') throw InputError(where + "sections are not supported; use flat keys");
    const auto eq = body.find('=');
    if (eq == std::string::npos) throw InputError(where + "expected key = value");
    const std::string key = trim(body.substr(0, eq));
    std::string value = trim(body.substr(eq + 1));
    if (!valid_key(key)) throw InputError(where + "invalid key '" + key + "'");
    if (value.empty()) throw InputError(where + "missing value for " + key);
    bool quoted = false;
    if (value.front() == '"') {
      if (value.size() < 2 || value.back() != '"') throw InputError(where + "unterminated string for " + key);
      value = value.substr(1, value.size() - 2);
      quoted = true;
    }
    values_[key] = value;
    is_string_[key] = quoted;
  }
}

void Config::read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read the config file");
  std::stringstream ss;
  ss << in.rdbuf();
  parse(ss.str(), path);
}

void Config::set_from_argument(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) throw InputError("option --set: expected key=value (got '" + assignment + "')");
  parse(assignment.substr(0, eq) + " = " + assignment.substr(eq + 1), "--set");
}

double Config::real(const std::string& key, double fallback) {
  used_[key] = true;
  auto it = values_.find(key);
  if (it == values_.end()) {
    std::ostringstream v;
    v.precision(17);
    v << fallback;
    values_[key] = v.str();
    return fallback;
  }
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw InputError("config key " + key + ": '" + it->second + "' is not a finite number");
  return v;
}

int Config::integer(const std::string& key, int fallback) {
  used_[key] = true;
  auto it = values_.find(key);
  if (it == values_.end()) {
    values_[key] = std::to_string(fallback);
    return fallback;
  }
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE || v > 2147483647L || v < -2147483647L)
    throw InputError("config key " + key + ": '" + it->second + "' is not an integer");
  return static_cast<int>(v);
}

bool Config::boolean(const std::string& key, bool fallback) {
  used_[key] = true;
  auto it = values_.find(key);
  if (it == values_.end()) {
    values_[key] = fallback ? "true" : "false";
    return fallback;
  }
  if (it->second == "true") return true;
  if (it->second == "false") return false;
  throw InputError("config key " + key + ": '" + it->second + "' is not true or false");
}

std::string Config::text(const std::string& key, const std::string& fallback) {
  used_[key] = true;
  auto it = values_.find(key);
  if (it == values_.end()) {
    values_[key] = fallback;
    is_string_[key] = true;
    return fallback;
  }
  return it->second;
}

std::vector<std::string> Config::unused_keys() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : values_)
    if (!used_.count(k)) out.push_back(k);
  return out;
}

std::string Config::to_toml() const {
  std::ostringstream out;
  for (const auto& [k, v] : values_) {
    auto s = is_string_.find(k);
    if (s != is_string_.end() && s->second)
      out << k << " = \"" << v << "\"\n";
    else
      out << k << " = " << v << '\n';
  }
  return out.str();
}

}  // namespace nscd
