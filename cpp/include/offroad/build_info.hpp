#pragma once
/// \file build_info.hpp
/// Versions of offroad and of the libraries it was built with.

#include <string>

namespace offroad {

/// offroad's version, "MAJOR.MINOR.PATCH".
std::string version();
/// The SUNDIALS version the library was built and linked against, e.g. "6.4.1".
std::string sundials_version();
/// The Eigen version the library was built with, e.g. "3.4.0".
std::string eigen_version();

}  // namespace offroad
