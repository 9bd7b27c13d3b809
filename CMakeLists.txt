cmake_minimum_required(VERSION 3.18)
project(langrrt LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(LANGRRT_BUILD_TESTS "Build the C++ unit tests (GoogleTest, run with ctest)" ON)
option(LANGRRT_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer (make sanitize)" OFF)
option(LANGRRT_FUZZERS "Build the libFuzzer harnesses in tests/fuzz (clang; make sanitize)" OFF)
if(LANGRRT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LANGRRT_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage for libFuzzer in the libraries too
endif()

find_package(box2d REQUIRED)
find_package(fcl REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ompl REQUIRED)

# The core, in three libraries that follow cpp/'s folders; none depends on libtorch.
# The world and its physics: maps, geometry, collision (FCL), Box2D, the renders.
add_library(langrrt_world STATIC
  cpp/world/geometry.cpp
  cpp/world/shapes.cpp
  cpp/world/robot.cpp
  cpp/world/map.cpp
  cpp/world/collision.cpp
  cpp/world/world.cpp
  cpp/world/physics.cpp
  cpp/world/canvas.cpp
  cpp/world/render.cpp
)
target_include_directories(langrrt_world PUBLIC cpp)
target_link_libraries(langrrt_world PUBLIC box2d::box2d fcl nlohmann_json::nlohmann_json)
# What the scene CNNs' geometry says of their features: the windows a change reaches, a view's
# distinct windows (the numbers are each CNN's, from its model; none are kept here).
add_library(langrrt_features STATIC
  cpp/features/scene_window.cpp
)
target_link_libraries(langrrt_features PUBLIC langrrt_world)
# The language side: command trees and the oracle that judges them.
add_library(langrrt_language STATIC
  cpp/language/command.cpp
  cpp/language/oracle.cpp
)
target_link_libraries(langrrt_language PUBLIC langrrt_world)
# The planner and its guides (OMPL).
add_library(langrrt_planner STATIC
  cpp/planner/planner.cpp
  cpp/planner/run.cpp
)
target_include_directories(langrrt_planner PUBLIC ${OMPL_INCLUDE_DIRS})
target_link_libraries(langrrt_planner PUBLIC langrrt_language ${OMPL_LIBRARIES})
# The expert's motion planning (OMPL's RRTConnect over the same SE(2) space as the planner's).
add_library(langrrt_navigation STATIC
  cpp/navigation/navigate.cpp
)
target_include_directories(langrrt_navigation PUBLIC ${OMPL_INCLUDE_DIRS})
target_link_libraries(langrrt_navigation PUBLIC langrrt_world ${OMPL_LIBRARIES})
# Timing loops and the OMPL benchmark log: tools, kept apart from the planners they measure (as
# OMPL keeps tools/benchmark apart from geometric/planners).
add_library(langrrt_bench STATIC
  cpp/bench/bench.cpp
  cpp/bench/benchmark_log.cpp
)
target_link_libraries(langrrt_bench PUBLIC langrrt_planner)
foreach(lib langrrt_world langrrt_features langrrt_language langrrt_planner langrrt_navigation langrrt_bench)
  target_compile_options(${lib} PRIVATE -Wall -Wextra -O2)
endforeach()
add_library(langrrt_core INTERFACE)
target_link_libraries(langrrt_core INTERFACE langrrt_planner langrrt_navigation langrrt_bench langrrt_features)

if(SKBUILD)
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(pybind11 CONFIG REQUIRED)
endif()

# libtorch, from the torch wheel in the Python environment (its CMake prefix): the TorchScript
# guide and the tools that use it. Nothing else links it.
option(LANGRRT_WITH_TORCH "Build the TorchScript guide, langrrt._torch and langrrt-plan (libtorch from the torch wheel)" ON)
if(LANGRRT_WITH_TORCH)
  if(NOT Torch_DIR)
    if(NOT SKBUILD)
      find_package(Python COMPONENTS Interpreter REQUIRED)
    endif()
    execute_process(COMMAND ${Python_EXECUTABLE} -c "import torch.utils; print(torch.utils.cmake_prefix_path)"
                    OUTPUT_VARIABLE TORCH_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE torch_found)
    if(NOT torch_found EQUAL 0)
      message(FATAL_ERROR "LANGRRT_WITH_TORCH: torch is not importable by ${Python_EXECUTABLE} (pip install torch==2.13.0, "
                          "or configure with -DLANGRRT_WITH_TORCH=OFF)")
    endif()
    list(APPEND CMAKE_PREFIX_PATH ${TORCH_PREFIX})
  endif()
  find_package(Torch REQUIRED CONFIG)
  get_filename_component(TORCH_LIB_DIR "${TORCH_LIBRARY}" DIRECTORY)
  add_library(langrrt_torchscript STATIC
    cpp/torchscript/direct_modules.cpp
    cpp/torchscript/export_probes.cpp
    cpp/torchscript/lexicon.cpp
    cpp/torchscript/node_kernels.cpp
    cpp/torchscript/torch_guide.cpp
  )
  # OpenSSL's SHA-256 (Debian's libssl-dev): the export's digests, of its weights (langrrt-plan) and
  # of its code (export_probes.cpp), checked at start-up.
  find_package(OpenSSL REQUIRED COMPONENTS Crypto)
  target_link_libraries(langrrt_torchscript PUBLIC langrrt_planner langrrt_features ${TORCH_LIBRARIES} OpenSSL::Crypto)
  target_compile_options(langrrt_torchscript PRIVATE -Wall -O2)
  # The per-node loops: -O3 vectorises them (at the baseline flags: SSE2, no FMA, one result on every x86-64 CPU).
  set_source_files_properties(cpp/torchscript/node_kernels.cpp PROPERTIES COMPILE_OPTIONS "-O3")
  add_executable(langrrt-plan cpp/tools/langrrt_plan.cpp)
  find_package(PNG REQUIRED)
  # jemalloc (Debian's libjemalloc-dev) as the planner's malloc: glibc's heap fragments under a
  # tree's mix of long-lived hidden states and short-lived tensors (a 4,000-node plan held 570 MB
  # where its live data peaked at 140 MB; with jemalloc 252 MB, and faster). --no-as-needed: the
  # executable names it, so its malloc is the one libtorch gets too.
  find_library(JEMALLOC_LIBRARY NAMES jemalloc REQUIRED)
  target_link_libraries(langrrt-plan PRIVATE langrrt_torchscript PNG::PNG OpenSSL::Crypto "-Wl,--no-as-needed" ${JEMALLOC_LIBRARY})
  # An RPATH into the wheel's lib/: no separate libtorch, no LD_LIBRARY_PATH.
  set_target_properties(langrrt-plan PROPERTIES BUILD_RPATH "${TORCH_LIB_DIR}" INSTALL_RPATH "${TORCH_LIB_DIR}")
endif()

# The Python extensions: _core (never linked against torch) and _torch (the TorchScript guide).
if(SKBUILD)
  pybind11_add_module(_core cpp/python/module.cpp cpp/python/bind_common.cpp cpp/python/bind_world.cpp
                      cpp/python/bind_features.cpp
                      cpp/python/bind_language.cpp cpp/python/bind_planner.cpp cpp/python/bind_navigation.cpp
                      cpp/python/bind_bench.cpp)
  target_link_libraries(_core PRIVATE langrrt_core)
  install(TARGETS _core DESTINATION langrrt)
  if(LANGRRT_WITH_TORCH)
    pybind11_add_module(_torch cpp/python/bind_torch.cpp)
    target_link_libraries(_torch PRIVATE langrrt_torchscript)
    set_target_properties(_torch PROPERTIES BUILD_RPATH "${TORCH_LIB_DIR}" INSTALL_RPATH "${TORCH_LIB_DIR}")
    install(TARGETS _torch DESTINATION langrrt)
    install(TARGETS langrrt-plan DESTINATION "${SKBUILD_SCRIPTS_DIR}")
  endif()
endif()

if(LANGRRT_FUZZERS)
  foreach(harness fuzz_map fuzz_state fuzz_extend)
    add_executable(${harness} tests/fuzz/${harness}.cpp)
    target_link_libraries(${harness} PRIVATE langrrt_world)
    target_link_options(${harness} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(${harness} PRIVATE LANGRRT_FUZZ_ROOM="${CMAKE_SOURCE_DIR}/tests/fuzz/room.json")
  endforeach()
endif()

if(LANGRRT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_executable(langrrt_tests
    tests/cpp/test_geometry.cpp
    tests/cpp/test_map.cpp
    tests/cpp/test_world.cpp
    tests/cpp/test_render.cpp
    tests/cpp/test_features.cpp
    tests/cpp/test_oracle.cpp
    tests/cpp/test_planner.cpp
    tests/cpp/test_navigate.cpp
  )
  target_link_libraries(langrrt_tests PRIVATE langrrt_core GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(langrrt_tests)
endif()
