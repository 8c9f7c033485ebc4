#pragma once
/// \file errors.hpp
/// The one domain-failure type of offroad. Input that breaks a documented rule
/// throws std::invalid_argument (Python: ValueError) naming the argument and
/// the value; offroad::Error is for well-formed input the method cannot serve.

#include <stdexcept>
#include <string>

namespace offroad {

/// A domain failure: the input is well formed but the method cannot serve it
/// (for instance the paper's weight rule yields a negative weight).
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace offroad
