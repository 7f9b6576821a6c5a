# Tests mirror the source folders. Every tests/<folder>/*_test.cc is one
# GoogleTest program, registered with CTest by test case and labelled by its
# folder kind (unit unless named otherwise). Benchmarks live in bench/ and are
# built, never run, by CTest.
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# shrinkrl_add_gtest(<source> LIBS <targets...> LABELS <labels...> [TIMEOUT <s>])
function(shrinkrl_add_gtest source)
  cmake_parse_arguments(ARG "" "TIMEOUT" "LIBS;LABELS" ${ARGN})
  get_filename_component(_name "${source}" NAME_WE)
  get_filename_component(_dir "${source}" DIRECTORY)
  get_filename_component(_folder "${_dir}" NAME)
  set(_target "${_folder}_${_name}")
  add_executable(${_target} "${source}")
  target_link_libraries(${_target} PRIVATE ${ARG_LIBS} shrinkrl_test_support
                        GTest::gtest_main GTest::gmock shrinkrl_warnings)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  gtest_discover_tests(${_target}
    TEST_PREFIX "${_folder}/"
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
endfunction()

if(SHRINKRL_BUILD_TESTS)
  file(GLOB _support_sources CONFIGURE_DEPENDS
    "${CMAKE_CURRENT_SOURCE_DIR}/support/*.cc")
  add_library(shrinkrl_test_support ${_support_sources})
  target_link_libraries(shrinkrl_test_support PUBLIC shrinkrl::envs
                        GTest::gtest PRIVATE shrinkrl_warnings)
  target_compile_definitions(shrinkrl_test_support PUBLIC
    SHRINKRL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    SHRINKRL_BINARY_DIR="${PROJECT_BINARY_DIR}")

  # Each test folder links only the library it tests, so a folder's tests
  # build while another folder is broken. tests/deploy runs the real built
  # `shrinkrl` binary end to end.
  foreach(_entry "common=shrinkrl::common=unit" "common/envs=shrinkrl::envs=unit"
                 "actor=shrinkrl::actor=unit" "model_server=shrinkrl::model_server=unit"
                 "learner=shrinkrl::in_process=unit" "rpc=shrinkrl::cli=integration"
                 "deploy=shrinkrl::cli=integration")
    string(REPLACE "=" ";" _entry "${_entry}")
    list(GET _entry 0 _folder)
    list(GET _entry 1 _lib)
    list(GET _entry 2 _label)
    file(GLOB _tests CONFIGURE_DEPENDS
      "${CMAKE_CURRENT_SOURCE_DIR}/${_folder}/*_test.cc")
    foreach(_test IN LISTS _tests)
      shrinkrl_add_gtest("${_test}" LIBS ${_lib} LABELS ${_label})
      get_filename_component(_stem "${_test}" NAME_WE)
      get_filename_component(_leaf "${_folder}" NAME)  # common/envs -> envs
      if(_label STREQUAL "unit" OR _folder STREQUAL "rpc")
        list(APPEND _unit_rpc_targets ${_leaf}_${_stem})
      endif()
      if(_folder STREQUAL "deploy")
        list(APPEND _end_to_end_targets ${_leaf}_${_stem})
      endif()
      if(_folder STREQUAL "deploy" OR _folder STREQUAL "rpc")
        add_dependencies(${_folder}_${_stem} ${SHRINKRL_BINARIES})
      endif()
    endforeach()
  endforeach()
  # tests/support/faults/: LD_PRELOAD faults the end-to-end tests load into
  # the real binaries.
  add_library(shrinkrl_fault_kill_after_rename MODULE
    "${CMAKE_CURRENT_SOURCE_DIR}/support/faults/kill_after_rename.cc")
  target_link_libraries(shrinkrl_fault_kill_after_rename PRIVATE ${CMAKE_DL_LIBS}
                        shrinkrl_warnings)
  add_dependencies(deploy_distributed_test shrinkrl_fault_kill_after_rename)
  target_compile_definitions(deploy_distributed_test PRIVATE
    SHRINKRL_FAULT_KILL_AFTER_RENAME="$<TARGET_FILE:shrinkrl_fault_kill_after_rename>")
  # It asks OpenSSL itself whether its state outlives the exit handlers.
  target_link_libraries(rpc_security_test PRIVATE OpenSSL::Crypto)
  # What `ctest -L unit` and `ctest -R '^rpc/'` run, for trees (the sanitizer
  # ones) that build only these: cmake --build B --target shrinkrl_unit_rpc_tests
  add_custom_target(shrinkrl_unit_rpc_tests DEPENDS ${_unit_rpc_targets})
  # The tests/deploy programs, which run the real binaries end to end (with
  # the binaries), for a tree whose unit and rpc tests run in a sanitizer
  # tree instead (deploy/test.sh).
  add_custom_target(shrinkrl_end_to_end_tests
    DEPENDS ${_end_to_end_targets} ${SHRINKRL_BINARIES})
endif()

# The Python module's tests (deploy/python/), with Debian's pytest, against
# the module and binaries of this tree.
if(SHRINKRL_BUILD_TESTS AND SHRINKRL_BUILD_PYTHON)
  add_test(NAME python/pytest
    COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider
            "${CMAKE_CURRENT_SOURCE_DIR}/python")
  set_tests_properties(python/pytest PROPERTIES LABELS integration TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SHRINKRL_BINARY_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
  add_dependencies(shrinkrl_end_to_end_tests shrinkrl_python)
endif()

if(SHRINKRL_FUZZ)
  add_subdirectory(fuzz)
endif()

# Deploy tests: shell scripts that need root (podman, network namespaces,
# a docker daemon of their own).
# They exit 77 (skipped) where they cannot run, except with CI=true.
if(SHRINKRL_BUILD_TESTS)
  foreach(_name compose netns swarm swarm-nodes)
    string(REPLACE "-" "_" _script "${_name}")
    add_test(NAME deploy/${_name}
      COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/deploy/${_script}_test.sh"
              "${PROJECT_BINARY_DIR}")
    set_tests_properties(deploy/${_name} PROPERTIES
      LABELS deploy SKIP_RETURN_CODE 77 TIMEOUT 1200 RUN_SERIAL TRUE)
  endforeach()
  # The Kubernetes manifests (deploy/k8s/) checked against the built
  # binaries' --help: no root, no cluster, about a second.
  add_test(NAME deploy/k8s
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/deploy/k8s_test.sh"
            "${PROJECT_BINARY_DIR}")
  set_tests_properties(deploy/k8s PROPERTIES LABELS integration TIMEOUT 60)
  # --metrics-listen of the three processes scraped by a real Prometheus on
  # loopback (no root); exits 77 without prometheus, except with CI=true.
  add_test(NAME deploy/prometheus
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/deploy/prometheus_test.sh"
            "${PROJECT_BINARY_DIR}")
  set_tests_properties(deploy/prometheus PROPERTIES LABELS integration
    SKIP_RETURN_CODE 77 TIMEOUT 600)
  # The statistics of tests/bench/results.py compare (Welch df, the exact
  # Mann–Whitney p) against closed forms; Python's standard library only.
  add_test(NAME bench/results
    COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/bench/results_test.py")
  set_tests_properties(bench/results PROPERTIES LABELS unit TIMEOUT 60)
endif()

if(SHRINKRL_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  file(GLOB _benches CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cc")
  foreach(_bench IN LISTS _benches)
    get_filename_component(_name "${_bench}" NAME_WE)
    add_executable(bench_${_name} "${_bench}")
    # shrinkrl::cli brings both services, for the loopback benchmarks.
    target_link_libraries(bench_${_name} PRIVATE shrinkrl::model_server
                          shrinkrl::cli benchmark::benchmark shrinkrl_warnings)
    list(APPEND _bench_targets bench_${_name})
  endforeach()
  add_custom_target(shrinkrl_benchmarks DEPENDS ${_bench_targets})
endif()
