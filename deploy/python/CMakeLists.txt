# The Python module `shrinkrl` (docs/python.md): the package in shrinkrl/ and
# its C++ core shrinkrl._core, assembled in <build>/python/shrinkrl so that
# PYTHONPATH=<build>/python imports it; `cmake --install` puts it where
# Debian's /usr/bin/python3 finds it.
add_library(shrinkrl_python_core STATIC vector_env.cc)
target_link_libraries(shrinkrl_python_core PUBLIC shrinkrl::envs
                      PRIVATE shrinkrl_warnings)

set(_package_dir "${PROJECT_BINARY_DIR}/python/shrinkrl")
pybind11_add_module(shrinkrl_python module.cc)
set_target_properties(shrinkrl_python PROPERTIES OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY "${_package_dir}")
target_link_libraries(shrinkrl_python PRIVATE shrinkrl_python_core
                      shrinkrl::cli shrinkrl_warnings)
target_compile_definitions(shrinkrl_python PRIVATE
  SHRINKRL_VERSION="${PROJECT_VERSION}")

set(_sources __init__.py __init__.pyi _spaces.py py.typed)
set(_copied)
foreach(_file IN LISTS _sources)
  add_custom_command(OUTPUT "${_package_dir}/${_file}"
    COMMAND "${CMAKE_COMMAND}" -E copy
            "${CMAKE_CURRENT_SOURCE_DIR}/shrinkrl/${_file}" "${_package_dir}/${_file}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/shrinkrl/${_file}" VERBATIM)
  list(APPEND _copied "${_package_dir}/${_file}")
endforeach()
add_custom_target(shrinkrl_python_package ALL DEPENDS ${_copied})
add_dependencies(shrinkrl_python shrinkrl_python_package)

# Debian's python3 reads /usr/local/lib/python3.X/dist-packages for the
# default prefix /usr/local. `cmake --install B --component python` installs
# the module alone (deploy/train.sh does).
set(_site "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages")
install(TARGETS shrinkrl_python LIBRARY DESTINATION "${_site}/shrinkrl"
        COMPONENT python)
foreach(_file IN LISTS _sources)
  install(FILES "shrinkrl/${_file}" DESTINATION "${_site}/shrinkrl"
          COMPONENT python)
endforeach()
