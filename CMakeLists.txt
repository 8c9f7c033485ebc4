cmake_minimum_required(VERSION 3.18)
project(offroad VERSION 0.1.0 LANGUAGES CXX C
        DESCRIPTION "Data-driven route planning, path planning and control for off-road driving")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(OFFROAD_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(OFFROAD_TOP_LEVEL ON)
endif()

if(SKBUILD)
  set(_offroad_default_tests OFF)
  set(_offroad_default_python ON)
else()
  set(_offroad_default_tests ${OFFROAD_TOP_LEVEL})
  set(_offroad_default_python OFF)
endif()
option(OFFROAD_BUILD_TESTS "Build the C++ tests (doctest)" ${_offroad_default_tests})
option(OFFROAD_BUILD_PYTHON "Build the Python module offroad._core (pybind11)" ${_offroad_default_python})
set(OFFROAD_SANITIZE "" CACHE STRING "Sanitizers for our own targets, e.g. address,undefined")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ---- dependencies (Debian: libeigen3-dev, libsundials-dev) -----------------
# A missing dependency says which Debian package gives it (a pip build needs them too).
find_package(Eigen3 3.3 NO_MODULE)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "offroad needs Eigen 3.3 or newer, which was not found. On Debian or Ubuntu: "
                      "sudo apt-get install libeigen3-dev (or set Eigen3_DIR to its share/eigen3/cmake folder).")
endif()
find_package(Threads REQUIRED)  # the closing Bellman pass runs on two threads
# No version in the call: SUNDIALS' version file may accept only its own major
# version, and we support 6 (Debian 12) and 7 (Debian 13).
find_package(SUNDIALS CONFIG)
if(NOT SUNDIALS_FOUND)
  message(FATAL_ERROR "offroad needs SUNDIALS 6 or newer (CVODE), which was not found. On Debian or Ubuntu: "
                      "sudo apt-get install libsundials-dev (or set SUNDIALS_DIR to its lib/cmake/sundials folder).")
endif()
if(SUNDIALS_VERSION VERSION_LESS 6)
  message(FATAL_ERROR "offroad needs SUNDIALS 6 or newer, found ${SUNDIALS_VERSION}")
endif()
# SUNDIALS 6 names its targets SUNDIALS::<lib>_shared; 7 adds SUNDIALS::<lib>
# and a SUNDIALS::core library.
set(OFFROAD_SUNDIALS_TARGETS "")
foreach(_lib cvode nvecserial)
  if(TARGET SUNDIALS::${_lib}_shared)
    list(APPEND OFFROAD_SUNDIALS_TARGETS SUNDIALS::${_lib}_shared)
  elseif(TARGET SUNDIALS::${_lib})
    list(APPEND OFFROAD_SUNDIALS_TARGETS SUNDIALS::${_lib})
  else()
    message(FATAL_ERROR "SUNDIALS ${SUNDIALS_VERSION} has no target for ${_lib}")
  endif()
endforeach()
if(TARGET SUNDIALS::core_shared)
  list(APPEND OFFROAD_SUNDIALS_TARGETS SUNDIALS::core_shared)
elseif(TARGET SUNDIALS::core)
  list(APPEND OFFROAD_SUNDIALS_TARGETS SUNDIALS::core)
endif()
message(STATUS "offroad: Eigen ${Eigen3_VERSION}, SUNDIALS ${SUNDIALS_VERSION} (${OFFROAD_SUNDIALS_TARGETS})")

# ---- the library --------------------------------------------------------------
if(SKBUILD)
  set(BUILD_SHARED_LIBS OFF)  # the extension module carries the library
endif()
add_library(offroad
  cpp/src/build_info.cpp
  cpp/src/dijkstra.cpp
  cpp/src/grid_graph.cpp
  cpp/src/join_search.cpp
  cpp/src/local_path.cpp
  cpp/src/memory.cpp
  cpp/src/reeds_shepp.cpp
  cpp/src/replanner.cpp
  cpp/src/route_planner.cpp
  cpp/src/simulation.cpp
  cpp/src/surface.cpp
  cpp/src/terrain_grid.cpp
  cpp/src/threads.cpp
  cpp/src/tiled.cpp
  cpp/src/trajectory.cpp
  cpp/src/value_iteration.cpp
  cpp/src/vector_rows.cpp
  cpp/src/vehicle.cpp
)
add_library(offroad::offroad ALIAS offroad)
target_compile_features(offroad PUBLIC cxx_std_17)
set_target_properties(offroad PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_EXTENSIONS OFF
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(offroad
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
target_link_libraries(offroad PUBLIC Eigen3::Eigen PRIVATE Threads::Threads ${OFFROAD_SUNDIALS_TARGETS})
target_compile_definitions(offroad PRIVATE OFFROAD_VERSION="${PROJECT_VERSION}")
# Same rounding on every machine: no fused multiply-add contraction, so the two
# solvers and the NumPy oracle compute each move cost identically.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(offroad PRIVATE -Wall -Wextra -Wpedantic -ffp-contract=off)
endif()

function(offroad_sanitize target)
  if(OFFROAD_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=${OFFROAD_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(${target} PRIVATE -fsanitize=${OFFROAD_SANITIZE})
  endif()
endfunction()
offroad_sanitize(offroad)

# ---- Python module (scikit-build-core, or -DOFFROAD_BUILD_PYTHON=ON) ------------
if(OFFROAD_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE
    cpp/bindings/module.cpp
    cpp/bindings/bind_info.cpp
    cpp/bindings/bind_join.cpp
    cpp/bindings/bind_local_path.cpp
    cpp/bindings/bind_replan.cpp
    cpp/bindings/bind_route.cpp
    cpp/bindings/bind_simulation.cpp
    cpp/bindings/bind_surface.cpp
    cpp/bindings/bind_tiled.cpp)
  target_link_libraries(_core PRIVATE offroad::offroad)
  target_compile_options(_core PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
  if(SKBUILD)
    install(TARGETS _core DESTINATION offroad)
  else()
    # A build-tree module for development: put build/python on PYTHONPATH beside python/.
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/offroad)
  endif()
endif()

# ---- install and export (plain CMake only; not inside the wheel) ----------------
if(NOT SKBUILD)
  install(TARGETS offroad EXPORT offroadTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY cpp/include/offroad DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(OFFROAD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/offroad)
  install(EXPORT offroadTargets NAMESPACE offroad:: DESTINATION ${OFFROAD_CMAKE_DIR})
  configure_package_config_file(cmake/offroadConfig.cmake.in ${PROJECT_BINARY_DIR}/offroadConfig.cmake
    INSTALL_DESTINATION ${OFFROAD_CMAKE_DIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/offroadConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/offroadConfig.cmake ${PROJECT_BINARY_DIR}/offroadConfigVersion.cmake
    DESTINATION ${OFFROAD_CMAKE_DIR})
endif()

# ---- tests ------------------------------------------------------------------
if(OFFROAD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
