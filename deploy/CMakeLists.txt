# The `shrinkrl` front end: a thin main that dispatches subcommands to the
# libraries. One file per subcommand under cli/.
add_library(shrinkrl_cli
  cli/commands.cc cli/credentials.cc cli/envs.cc cli/eval.cc
  cli/gradient_study.cc cli/health.cc cli/launch.cc cli/metrics_flags.cc
  cli/plot.cc cli/process_flags.cc cli/replay.cc cli/security_flags.cc
  cli/sweep.cc cli/train.cc
  cli/train_flags.cc cli/version.cc)
add_library(shrinkrl::cli ALIAS shrinkrl_cli)
target_link_libraries(shrinkrl_cli PUBLIC shrinkrl::learner_rpc
                      shrinkrl::in_process shrinkrl::actor_rpc
                      shrinkrl::model_server_rpc CLI11::CLI11
                      PRIVATE shrinkrl_warnings)
target_compile_definitions(shrinkrl_cli PUBLIC SHRINKRL_VERSION="${PROJECT_VERSION}")

# `shrinkrl render` and `--video-every`: headless rendering (EGL) and
# ffmpeg, in the front end and the learner only, so that actors and the
# model server do not load libEGL.
add_library(shrinkrl_render cli/render.cc render/eval_video.cc
  render/frame_renderer.cc render/video_writer.cc)
target_link_libraries(shrinkrl_render PUBLIC shrinkrl::cli OpenGL::EGL
                      PRIVATE shrinkrl_warnings)

# The front end and the three processes of docs/design.md §1, which `shrinkrl
# train` starts as children (it finds them beside itself).
set(SHRINKRL_BINARIES shrinkrl shrinkrl-actor shrinkrl-learner
    shrinkrl-model-server)
add_executable(shrinkrl cli/main.cc)
add_executable(shrinkrl-actor cli/actor_main.cc)
add_executable(shrinkrl-learner cli/learner_main.cc)
add_executable(shrinkrl-model-server cli/model_server_main.cc)
foreach(_binary IN LISTS SHRINKRL_BINARIES)
  target_link_libraries(${_binary} PRIVATE shrinkrl::cli shrinkrl_warnings)
endforeach()
target_link_libraries(shrinkrl PRIVATE shrinkrl_render)
target_link_libraries(shrinkrl-learner PRIVATE shrinkrl_render)
install(TARGETS ${SHRINKRL_BINARIES} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# `shrinkrl plot` runs plot_run.py: installed beside the binary, or from the
# source tree in a build directory.
target_compile_definitions(shrinkrl_cli PRIVATE
  SHRINKRL_PLOT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  SHRINKRL_PLOT_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/shrinkrl")
install(FILES plot_run.py DESTINATION ${CMAKE_INSTALL_DATADIR}/shrinkrl)
set(SHRINKRL_BINARIES ${SHRINKRL_BINARIES} PARENT_SCOPE)

if(SHRINKRL_BUILD_PYTHON)
  add_subdirectory(python)
endif()
