# libFuzzer targets (-DSHRINKRL_FUZZ=ON, clang): one <name>_fuzz.cc each,
# built as fuzz_<name>; run them with tests/fuzz/run.sh BUILD_DIR SECONDS.
# The libraries they call are built with ASan + UBSan and coverage
# (-fsanitize=fuzzer-no-link, from shrinkrl_arch).
file(GLOB _fuzzers CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc")
set(_fuzz_targets)
foreach(_source IN LISTS _fuzzers)
  get_filename_component(_name "${_source}" NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" _name "${_name}")
  add_executable(fuzz_${_name} "${_source}")
  target_link_libraries(fuzz_${_name} PRIVATE shrinkrl::cli shrinkrl_warnings)
  target_compile_options(fuzz_${_name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${_name} PRIVATE -fsanitize=fuzzer)
  list(APPEND _fuzz_targets fuzz_${_name})
endforeach()
add_custom_target(shrinkrl_fuzzers DEPENDS ${_fuzz_targets})

# The seed-corpus generator (not a fuzzer): fuzz_make_corpus DIR.
add_executable(fuzz_make_corpus make_corpus.cc)
target_link_libraries(fuzz_make_corpus PRIVATE shrinkrl::cli shrinkrl_warnings)
add_dependencies(shrinkrl_fuzzers fuzz_make_corpus)
