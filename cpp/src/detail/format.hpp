#pragma once
// Number formatting for error messages.

#include <sstream>
#include <string>

namespace offroad::detail {

inline std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

}  // namespace offroad::detail
