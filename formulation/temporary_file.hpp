#pragma once
// Atomic file output: a temporary file beside the target (same folder, so the rename
// is atomic), flushed and renamed onto the target by commit(), removed otherwise. An
// interrupted writer never leaves a half-written target. Shared by the FCLIB writer
// (formulation/fclib.cpp) and the snapshots (contact/snapshot.cpp); Error is the
// caller's exception type, constructed from "TARGET: what went wrong".

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

namespace nscd {

template <class Error>
class TemporaryFile {
 public:
  explicit TemporaryFile(const std::string& target) : target_(target) {
    std::string pattern = target + ".tmp.XXXXXX";
    const int descriptor = ::mkstemp(pattern.data());
    if (descriptor < 0) fail("cannot create the temporary file " + pattern + ": " + std::strerror(errno));
    name_ = pattern;
    const bool readable = ::fchmod(descriptor, 0644) == 0;  // mkstemp makes it owner-only
    const int saved_errno = errno;
    ::close(descriptor);
    if (!readable) fail("cannot set the permissions of " + name_ + ": " + std::strerror(saved_errno));
  }
  ~TemporaryFile() {
    if (!name_.empty()) std::remove(name_.c_str());
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  const std::string& name() const { return name_; }

  // Flushes the finished file to disk and renames it onto the target.
  void commit() {
    const int descriptor = ::open(name_.c_str(), O_RDONLY);
    const bool flushed = descriptor >= 0 && ::fsync(descriptor) == 0;
    const int saved_errno = errno;
    if (descriptor >= 0) ::close(descriptor);
    if (!flushed) fail("cannot flush " + name_ + ": " + std::strerror(saved_errno));
    if (std::rename(name_.c_str(), target_.c_str()) != 0)
      fail("cannot rename " + name_ + " onto the file: " + std::strerror(errno));
    name_.clear();
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw Error(target_ + ": " + what); }

  std::string target_;
  std::string name_;
};

// Writes text to path atomically (PATH.tmp.PID in the same folder, then a rename onto
// PATH). Throws Error("PATH: what went wrong") when it cannot be written; nothing is
// left behind then. The CLI's and the granular drivers' text outputs.
template <class Error>
void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path + ": cannot write (" + std::strerror(errno) + ")");
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw Error(path + ": write failed");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot rename into place (" + std::strerror(errno) + ")");
  }
}

}  // namespace nscd
