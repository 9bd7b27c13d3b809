cmake_minimum_required(VERSION 3.18)
project(langrrt LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(LANGRRT_BUILD_TESTS "Build the C++ unit tests (GoogleTest, run with ctest)" ON)

find_package(box2d REQUIRED)
find_package(fcl REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ompl REQUIRED)

# The core: everything that runs once per tree node.
add_library(langrrt_core STATIC
  cpp/geometry.cpp
  cpp/shapes.cpp
  cpp/robot.cpp
  cpp/map.cpp
  cpp/collision.cpp
  cpp/world.cpp
  cpp/physics.cpp
  cpp/canvas.cpp
  cpp/render.cpp
  cpp/bench.cpp
  cpp/command.cpp
  cpp/oracle.cpp
  cpp/planner.cpp
  cpp/navigate.cpp
)
target_include_directories(langrrt_core PUBLIC cpp ${OMPL_INCLUDE_DIRS})
target_link_libraries(langrrt_core PUBLIC box2d::box2d fcl nlohmann_json::nlohmann_json ${OMPL_LIBRARIES})
target_compile_options(langrrt_core PRIVATE -Wall -Wextra -O2)

# The Python extension (never linked against torch).
if(SKBUILD)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core cpp/bindings.cpp cpp/bind_planner.cpp)
  target_link_libraries(_core PRIVATE langrrt_core)
  install(TARGETS _core DESTINATION langrrt)
endif()

if(LANGRRT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_executable(langrrt_tests
    tests/cpp/test_geometry.cpp
    tests/cpp/test_map.cpp
    tests/cpp/test_world.cpp
    tests/cpp/test_render.cpp
    tests/cpp/test_oracle.cpp
    tests/cpp/test_planner.cpp
    tests/cpp/test_navigate.cpp
  )
  target_link_libraries(langrrt_tests PRIVATE langrrt_core GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(langrrt_tests)
endif()
