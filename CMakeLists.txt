# shrinkrl: distributed actor-learner PPO / PPO-STS / PPO-MBS on MuJoCo.
# Builds only against Debian 12 packages; see deploy/install-deps.sh.
cmake_minimum_required(VERSION 3.25)
project(shrinkrl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SHRINKRL_PORTABLE "Build for baseline x86-64 instead of x86-64-v3 (AVX2/FMA)" OFF)
# OFF, address (ASan + UBSan; ON means address, as before) or thread (TSan).
# Build with clang (CC=clang CXX=clang++); tests/sanitizers/ holds the
# suppressions for the uninstrumented Debian gRPC, protobuf and abseil.
set(SHRINKRL_SANITIZE OFF CACHE STRING "Sanitizers: OFF, address (ASan+UBSan) or thread (TSan)")
set_property(CACHE SHRINKRL_SANITIZE PROPERTY STRINGS OFF address thread)
# libFuzzer targets in tests/fuzz (clang only; implies SHRINKRL_SANITIZE=address).
option(SHRINKRL_FUZZ "Build the libFuzzer targets in tests/fuzz (clang)" OFF)
option(SHRINKRL_BUILD_TESTS "Build the unit/integration tests" ON)
option(SHRINKRL_BUILD_BENCH "Build the Google Benchmark programs in tests/bench" ON)
# The Python module (deploy/python/): built when Python's headers and
# pybind11 are found, in trees without sanitizers.
option(SHRINKRL_PYTHON "Build the Python module when python3-dev and pybind11-dev are present" ON)
set(SHRINKRL_BUILD_PYTHON OFF)
if(SHRINKRL_PYTHON AND SHRINKRL_SANITIZE STREQUAL "OFF" AND NOT SHRINKRL_FUZZ)
  # Debian's interpreter, not one earlier on PATH (pyenv, a venv).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    set(SHRINKRL_BUILD_PYTHON ON)
    # The libraries go into the module too. Without semantic interposition
    # the code is the same as without -fPIC (inlining, hence rounding).
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
    add_compile_options(-fno-semantic-interposition)
  else()
    message(STATUS "shrinkrl: no Python module (needs python3-dev and pybind11-dev)")
  endif()
endif()
# For scripts that read the cache (deploy/train.sh).
set(SHRINKRL_BUILD_PYTHON ${SHRINKRL_BUILD_PYTHON} CACHE INTERNAL
    "Whether this tree builds the Python module")

# Warnings live in one place; every target of ours links this.
add_library(shrinkrl_warnings INTERFACE)
target_compile_options(shrinkrl_warnings INTERFACE -Wall -Wextra -Wpedantic
                       -Wno-unused-parameter)

# Target ISA: Eigen is several times faster with AVX2/FMA. Binaries built for
# x86-64-v3 check the CPU at start-up (common/cpu_check.cc) and say that a
# portable build is needed instead of dying on SIGILL.
add_library(shrinkrl_arch INTERFACE)
if(NOT SHRINKRL_PORTABLE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(shrinkrl_arch INTERFACE -march=x86-64-v3)
  target_compile_definitions(shrinkrl_arch INTERFACE SHRINKRL_X86_64_V3=1)
endif()
if(SHRINKRL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SHRINKRL_FUZZ needs clang (CXX=clang++)")
  endif()
  if(NOT SHRINKRL_SANITIZE)
    set(SHRINKRL_SANITIZE address)
  endif()
endif()
string(TOLOWER "${SHRINKRL_SANITIZE}" _sanitize)
if(_sanitize STREQUAL "address" OR _sanitize STREQUAL "on")
  set(SHRINKRL_SANITIZE_FLAGS -fsanitize=address,undefined)
  set(_recover -fno-sanitize-recover=undefined)
elseif(_sanitize STREQUAL "thread")
  set(SHRINKRL_SANITIZE_FLAGS -fsanitize=thread)
  set(_recover)
elseif(SHRINKRL_SANITIZE)
  message(FATAL_ERROR "SHRINKRL_SANITIZE must be OFF, address or thread, not ${SHRINKRL_SANITIZE}")
endif()
if(SHRINKRL_SANITIZE_FLAGS)
  target_compile_options(shrinkrl_arch INTERFACE ${SHRINKRL_SANITIZE_FLAGS}
                         -fno-omit-frame-pointer ${_recover})
  target_link_options(shrinkrl_arch INTERFACE ${SHRINKRL_SANITIZE_FLAGS})
endif()
# Coverage feedback for the fuzzers reaches into our libraries too.
if(SHRINKRL_FUZZ)
  target_compile_options(shrinkrl_arch INTERFACE -fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(mujoco CONFIG REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS EGL)  # Headless `shrinkrl render`.
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL 3 REQUIRED)  # Certificates checks and throwaway ones.

# Under TSan every executable carries the annotations of Debian's
# uninstrumented absl::Mutex (see the file), whole: nothing references its
# definitions, which replace abseil's at run time.
if(_sanitize STREQUAL "thread")
  add_library(shrinkrl_tsan_absl_mutex STATIC tests/sanitizers/tsan_absl_mutex.cc)
  target_link_libraries(shrinkrl_tsan_absl_mutex PRIVATE absl::synchronization)
  target_compile_options(shrinkrl_tsan_absl_mutex PRIVATE -fsanitize=thread)
  target_link_libraries(shrinkrl_arch INTERFACE
                        "$<LINK_LIBRARY:WHOLE_ARCHIVE,shrinkrl_tsan_absl_mutex>")
endif()

# Where installed binaries find the task model files at run time.
include(GNUInstallDirs)
set(SHRINKRL_ASSET_INSTALL_DIR "${CMAKE_INSTALL_DATADIR}/shrinkrl/assets")

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(actor)
add_subdirectory(model_server)
add_subdirectory(learner)
add_subdirectory(deploy)

if(SHRINKRL_BUILD_TESTS OR SHRINKRL_BUILD_BENCH OR SHRINKRL_FUZZ)
  enable_testing()
  add_subdirectory(tests)
endif()
