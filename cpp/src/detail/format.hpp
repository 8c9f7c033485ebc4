#pragma once
// Number formatting for error messages.

#include <sstream>
#include <stdexcept>
#include <string>

namespace offroad::detail {

inline std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

/// Throws std::invalid_argument "<name> must be <what>, got <value>" unless ok.
inline void require(bool ok, const char* name, double value, const char* what) {
  if (!ok) throw std::invalid_argument(std::string(name) + " must be " + what + ", got " + num(value));
}

}  // namespace offroad::detail
