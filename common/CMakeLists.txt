# shrinkrl::common: numerics, RL building blocks, the MuJoCo task layer,
# checkpoint format and status helpers. Nothing here talks gRPC.
add_library(shrinkrl_common
  adam.cc checkpoint.cc crc32c.cc file_util.cc gae.cc gemm.cc grad_smoother.cc
  gradient_study.cc metrics.cc metrics_http.cc normalizer.cc policy_snapshot.cc
  ppo.cc random.cc shrinkage.cc state_codec.cc trajectory.cc wire.cc
  fork_join_pool.cc)
add_library(shrinkrl::common ALIAS shrinkrl_common)
target_include_directories(shrinkrl_common PUBLIC "${PROJECT_SOURCE_DIR}")
# OpenBLAS (Debian's libopenblas-dev) for the large float products of
# common/gemm.cc; without it every product stays with Eigen.
option(SHRINKRL_BLAS "Use OpenBLAS for large float matrix products" ON)
if(SHRINKRL_BLAS)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
  target_link_libraries(shrinkrl_common PRIVATE PkgConfig::OPENBLAS)
  set_source_files_properties(gemm.cc PROPERTIES
    COMPILE_DEFINITIONS SHRINKRL_HAVE_OPENBLAS=1)
else()
  set_source_files_properties(gemm.cc PROPERTIES
    COMPILE_DEFINITIONS SHRINKRL_HAVE_OPENBLAS=0)
endif()
target_link_libraries(shrinkrl_common
  PUBLIC shrinkrl::proto Eigen3::Eigen
         absl::status absl::statusor absl::strings absl::str_format
         absl::random_random absl::synchronization absl::time
         Threads::Threads shrinkrl_arch
  PRIVATE shrinkrl_warnings)

# The CPU check must itself run on any x86-64, so it is built without the
# x86-64-v3 flags and linked into every binary as an object (a static library
# member with no referenced symbol would be dropped by the linker).
add_library(shrinkrl_cpu_check OBJECT cpu_check.cc)
target_link_libraries(shrinkrl_cpu_check PRIVATE shrinkrl_warnings)
if(NOT SHRINKRL_PORTABLE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_definitions(shrinkrl_cpu_check PRIVATE SHRINKRL_X86_64_V3=1)
endif()
target_link_libraries(shrinkrl_common PUBLIC
  $<TARGET_OBJECTS:shrinkrl_cpu_check>)

add_subdirectory(envs)
add_subdirectory(rpc)
