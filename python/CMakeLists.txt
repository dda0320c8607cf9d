# The Python package raygate: the extension raygate._core over the project's libraries and
# the pure-Python modules beside it, laid out in build/python/raygate so that
# PYTHONPATH=build/python imports it. Built for the interpreter CMake is given
# (-DPython_EXECUTABLE=.venv/bin/python; scripts/python-env.sh makes that environment),
# by default .venv's when it exists, never merely the first python3 on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS ${PROJECT_SOURCE_DIR}/.venv/bin/python)
  set(Python_EXECUTABLE ${PROJECT_SOURCE_DIR}/.venv/bin/python CACHE FILEPATH "Interpreter the module is built for")
endif()
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)
message(STATUS "raygate Python module for ${Python_EXECUTABLE} (Python ${Python_VERSION})")

set(package_dir ${PROJECT_BINARY_DIR}/python/raygate)
file(GLOB core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no link-time optimisation or stripping, so the module's code is compiled as the
# binary's is.
pybind11_add_module(raygate_python MODULE NO_EXTRAS ${core_sources})
target_link_libraries(raygate_python PRIVATE raygate_eval raygate_train raygate_oracle raygate_generator
                      raygate_dataset raygate_base)
set_target_properties(raygate_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${package_dir})

# The pure-Python files, copied beside the extension when they change.
file(GLOB_RECURSE py_sources CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/raygate
     ${CMAKE_CURRENT_SOURCE_DIR}/raygate/*.py)
set(py_outputs)
foreach(f ${py_sources})
  add_custom_command(OUTPUT ${package_dir}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/raygate/${f} ${package_dir}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/raygate/${f})
  list(APPEND py_outputs ${package_dir}/${f})
endforeach()
add_custom_target(raygate_python_files ALL DEPENDS ${py_outputs})
add_dependencies(raygate_python raygate_python_files)

set(RAYGATE_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages
    CACHE PATH "Where cmake --install puts the package raygate (relative to the prefix)")
install(TARGETS raygate_python LIBRARY DESTINATION ${RAYGATE_PYTHON_INSTALL_DIR}/raygate)
# The MP4 plugin beside the extension, where eval/mp4_plugin.cpp looks first.
install(TARGETS raygate_mp4 LIBRARY DESTINATION ${RAYGATE_PYTHON_INSTALL_DIR}/raygate)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/raygate/ DESTINATION ${RAYGATE_PYTHON_INSTALL_DIR}/raygate
        FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

if(RAYGATE_BUILD_TESTS)
  # The pytest suites, run by CTest with the interpreter the module was built for; they need
  # the binary too (the Python and CLI evaluations are compared). One CTest test per file.
  file(GLOB py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(t ${py_tests})
    get_filename_component(name ${t} NAME_WE)
    add_test(NAME python_${name}
             COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python
                     RAYGATE_BINARY=$<TARGET_FILE:raygate> OMP_WAIT_POLICY=passive
                     ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t})
    # A high COST starts them first: the examples train for minutes, and started last they
    # would run alone at the end of the suite.
    set_tests_properties(python_${name} PROPERTIES TIMEOUT 900 LABELS python COST 1000)
  endforeach()
endif()
