find_package(doctest REQUIRED)
include(doctest)

add_executable(offroad_tests
  main.cpp
  test_build_info.cpp
  test_grid_graph.cpp
  test_local_path.cpp
  test_replanner.cpp
  test_retime.cpp
  test_reverse.cpp
  test_vehicle.cpp
  test_route_planner.cpp
  test_surface.cpp
  test_terrain_grid.cpp)
target_link_libraries(offroad_tests PRIVATE offroad::offroad doctest::doctest)
target_compile_options(offroad_tests PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
offroad_sanitize(offroad_tests)
doctest_discover_tests(offroad_tests)
