// Errors at the library's boundaries (files, options, data sets). The per-frame path does not throw:
// it returns statuses; these exceptions are for input that cannot be used at all.
#pragma once

#include <stdexcept>
#include <string>

namespace ptzmr {

// Bad input or a failed I/O operation; what() is one line meant for the user.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Throws Error(message) unless condition holds. For checking options and inputs at a boundary.
inline void Require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace ptzmr
