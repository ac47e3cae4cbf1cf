#pragma once
// Flat key = value configuration (a TOML subset: one `key = value` per line, values
// are numbers, true/false or "strings", `#` starts a comment; [sections] are not
// used). Read from a file, overridden from the command line (--set key=value), and
// written back in full next to the results, so every run states the parameters it used.

#include <map>
#include <string>
#include <vector>

namespace nscd {

class Config {
 public:
  // Parses TOML-subset text; throws InputError("SOURCE:LINE: what is wrong").
  void parse(const std::string& text, const std::string& source);
  void read_file(const std::string& path);
  // "key=value" from the command line.
  void set_from_argument(const std::string& assignment);
  void set(const std::string& key, const std::string& value) { values_[key] = value; }
  // A value written quoted by to_toml (a path may hold '#' or spaces).
  void set_text(const std::string& key, const std::string& value) {
    values_[key] = value;
    is_string_[key] = true;
  }

  bool has(const std::string& key) const { return values_.count(key) > 0; }
  const std::map<std::string, std::string>& values() const { return values_; }

  // Typed access with the default used (and recorded) when the key is absent.
  // Range errors throw InputError naming the key.
  double real(const std::string& key, double fallback);
  int integer(const std::string& key, int fallback);
  bool boolean(const std::string& key, bool fallback);
  std::string text(const std::string& key, const std::string& fallback);

  // Keys given but never read (typos): empty when every key was used.
  std::vector<std::string> unused_keys() const;
  // The full set, as TOML-subset text (strings quoted), sorted by key.
  std::string to_toml() const;

 private:
  std::map<std::string, std::string> values_;  // raw text of each value (strings unquoted)
  std::map<std::string, bool> is_string_;
  mutable std::map<std::string, bool> used_;
};

}  // namespace nscd
