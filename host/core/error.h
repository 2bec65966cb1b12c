#pragma once
// Errors the user can act on (bad input, limits, missing device). The CLI prints what() as
// one line and exits non-zero; programmer errors use assert instead.
#include <stdexcept>
#include <string>

namespace polytile {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace polytile
