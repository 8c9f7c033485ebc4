#include "offroad/build_info.hpp"

#include <doctest/doctest.h>

TEST_CASE("build info names the versions and SUNDIALS links and runs") {
  CHECK(offroad::version() == "0.1.0");
  const std::string s = offroad::sundials_version();
  REQUIRE(!s.empty());
  CHECK((s[0] == '6' || s[0] == '7'));
  CHECK(offroad::eigen_version().rfind("3.", 0) == 0);
}
