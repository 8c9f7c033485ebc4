# A separate project that uses an installed offroad, as a user's would:
#   cmake -S tests/cpp/consumer -B build/consumer -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.18)
project(offroad_consumer LANGUAGES C CXX)

find_package(offroad 0.1 CONFIG REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE offroad::offroad)

enable_testing()
add_test(NAME consumer COMMAND consumer)
