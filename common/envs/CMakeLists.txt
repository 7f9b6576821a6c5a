# shrinkrl::envs: the MuJoCo task layer (Gym-v3-compatible tasks) and the
# tasks' MJCF model files, which are installed and found at run time.
add_library(shrinkrl_envs
  ant.cc assets.cc env.cc halfcheetah.cc hopper.cc humanoid.cc
  inverted_double_pendulum.cc inverted_pendulum.cc mujoco_errors.cc pusher.cc
  reacher.cc registry.cc swimmer.cc task_util.cc walker2d.cc)
add_library(shrinkrl::envs ALIAS shrinkrl_envs)
target_link_libraries(shrinkrl_envs PUBLIC shrinkrl::common mujoco::mujoco
                      PRIVATE shrinkrl_warnings)
target_compile_definitions(shrinkrl_envs PRIVATE
  SHRINKRL_ASSET_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets"
  SHRINKRL_ASSET_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/shrinkrl/assets")
install(DIRECTORY assets/ DESTINATION "${SHRINKRL_ASSET_INSTALL_DIR}")
