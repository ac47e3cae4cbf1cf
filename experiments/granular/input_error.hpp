#pragma once
// Bad input to the granular science (parameters, config files, run folders and their
// checkpoints): one line naming the file, parameter or key. The nscd CLI maps it to
// its bad-input exit code (2), as it does its own usage errors.

#include <stdexcept>

namespace nscd {

class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace nscd
