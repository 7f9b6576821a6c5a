# The `shrinkrl` front end: a thin main that dispatches subcommands to the
# libraries. One file per subcommand under cli/.
file(GLOB _cli_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc")
list(FILTER _cli_sources EXCLUDE REGEX ".*/main\\.cc$")
add_library(shrinkrl_cli ${_cli_sources})
add_library(shrinkrl::cli ALIAS shrinkrl_cli)
target_link_libraries(shrinkrl_cli PUBLIC shrinkrl::learner CLI11::CLI11
                      PRIVATE shrinkrl_warnings)
target_compile_definitions(shrinkrl_cli PUBLIC SHRINKRL_VERSION="${PROJECT_VERSION}")

add_executable(shrinkrl cli/main.cc)
target_link_libraries(shrinkrl PRIVATE shrinkrl::cli shrinkrl_warnings)
install(TARGETS shrinkrl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# `shrinkrl plot` runs plot_run.py: installed beside the binary, or from the
# source tree in a build directory.
target_compile_definitions(shrinkrl_cli PRIVATE
  SHRINKRL_PLOT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  SHRINKRL_PLOT_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/shrinkrl")
install(FILES plot_run.py DESTINATION ${CMAKE_INSTALL_DATADIR}/shrinkrl)
