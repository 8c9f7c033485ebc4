#pragma once
// Number formatting for error messages, and the one message style of the
// parameter structs' validate(): "<Struct>.<field> = <value>: expected <rule>".

#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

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

/// A value as the parameter messages show it: integers exactly, bools as true / false, doubles by num.
template <class T>
std::string value_text(T v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (std::is_integral_v<T>) {
    return std::to_string(v);
  } else {
    return num(static_cast<double>(v));
  }
}

/// The error of a parameter struct's field: "<owner>.<field> = <value>: expected <rule>"
/// (e.g. "VehicleParams.wheelbase = nan: expected a finite length > 0 m").
inline std::invalid_argument field_error(const char* owner, const std::string& field, const std::string& value,
                                         const std::string& rule) {
  return std::invalid_argument(std::string(owner) + "." + field + " = " + value + ": expected " + rule);
}

/// Throws field_error(owner, field, value, rule) unless ok.
template <class T>
void check(bool ok, const char* owner, const char* field, T value, const char* rule) {
  if (!ok) throw field_error(owner, field, value_text(value), rule);
}

}  // namespace offroad::detail
