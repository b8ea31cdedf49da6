# The Python package `gazeprompt` (docs/python.md): the nanobind extension gazeprompt._core over
# the C++ libraries (gp_core, gp_io, gp_prompt, gp_runtime, gp_sim, gp_analysis) and the
# pure-Python modules beside it (python/gazeprompt). Built by the normal build when nanobind is
# importable from GP_VENV's interpreter (scripts/setup.sh installs it, requirements-python.txt),
# and by `pip install .` (scikit-build-core, pyproject.toml), which builds only this target.
# The build tree gets an importable package at ${CMAKE_BINARY_DIR}/python/gazeprompt (the .py
# files copied, the extension beside them); the pytest suite (python/tests) runs against it.
set(GP_BUILD_PYTHON AUTO CACHE STRING "Build the Python package: AUTO (when nanobind is found), ON, OFF")
set_property(CACHE GP_BUILD_PYTHON PROPERTY STRINGS AUTO ON OFF)
if(GP_BUILD_PYTHON STREQUAL "OFF")
  return()
endif()

set(gp_python_missing "")
if(GP_PYTHON STREQUAL "")
  set(gp_python_missing "no Python environment (GP_VENV)")
elseif(NOT TARGET gp_runtime OR NOT TARGET gp_prompt OR NOT TARGET gp_sim OR NOT TARGET gp_analysis)
  set(gp_python_missing "gp_runtime, gp_prompt, gp_sim and gp_analysis are needed (libtorch, Arrow, FFmpeg)")
else()
  execute_process(COMMAND ${GP_PYTHON} -m nanobind --cmake_dir OUTPUT_VARIABLE gp_nanobind_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE gp_nanobind_rc)
  if(NOT gp_nanobind_rc EQUAL 0)
    set(gp_python_missing "nanobind is not installed in ${GP_VENV} (requirements-python.txt)")
  endif()
endif()
if(NOT gp_python_missing STREQUAL "")
  if(GP_BUILD_PYTHON STREQUAL "ON" OR (GP_CI AND NOT SKBUILD))
    message(FATAL_ERROR "Python package: ${gp_python_missing}")
  endif()
  message(WARNING "Python package not built: ${gp_python_missing}")
  return()
endif()

set(Python_EXECUTABLE ${GP_PYTHON})
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED PATHS ${gp_nanobind_dir} NO_DEFAULT_PATH)

# Three translation units: the torch-free bindings, the dataset/sim bindings and the one that
# includes libtorch's headers (the streaming predictor), so an edit recompiles one of them.
nanobind_add_module(gazeprompt_python NB_STATIC
  ext/module.cpp ext/bind_data.cpp ext/bind_runtime.cpp)
set_target_properties(gazeprompt_python PROPERTIES OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/gazeprompt
  # Installed into site-packages/gazeprompt: torch's and pyarrow's libraries are its siblings.
  INSTALL_RPATH "$ORIGIN/../torch/lib;$ORIGIN/../pyarrow")
# nanobind's and Python's headers are third-party: no project warnings (-Werror) from them.
foreach(dep nanobind-static Python::Module)
  get_target_property(dep_includes ${dep} INTERFACE_INCLUDE_DIRECTORIES)
  if(dep_includes)
    set_property(TARGET ${dep} APPEND PROPERTY INTERFACE_SYSTEM_INCLUDE_DIRECTORIES ${dep_includes})
  endif()
endforeach()
target_include_directories(gazeprompt_python PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/ext)
target_link_libraries(gazeprompt_python PRIVATE gp_version gp_runtime gp_prompt gp_sim gp_analysis gp_io gp_core gp_warnings)

# The importable package in the build tree: the sources copied beside the extension.
file(GLOB_RECURSE gp_python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gazeprompt/*)
list(FILTER gp_python_sources EXCLUDE REGEX "__pycache__")
set(gp_python_copied "")
foreach(src ${gp_python_sources})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${src})
  set(dst ${CMAKE_BINARY_DIR}/python/${rel})
  add_custom_command(OUTPUT ${dst} COMMAND ${CMAKE_COMMAND} -E copy ${src} ${dst} DEPENDS ${src} VERBATIM)
  list(APPEND gp_python_copied ${dst})
endforeach()
add_custom_target(gazeprompt_python_files ALL DEPENDS ${gp_python_copied})
add_dependencies(gazeprompt_python gazeprompt_python_files)

install(TARGETS gazeprompt_python LIBRARY DESTINATION gazeprompt COMPONENT python)
set(GP_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python PARENT_SCOPE)

if(GP_BUILD_TESTS)
  file(GLOB gp_python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(script ${gp_python_tests})
    get_filename_component(stem ${script} NAME_WE)
    set(labels unit)
    if(stem STREQUAL "test_pip_install")
      set(labels slow)
    endif()
    gp_add_pytest(NAME python_${stem} SCRIPT ${script} LABELS ${labels} TIMEOUT 900
                  PYTHONPATH ${CMAKE_BINARY_DIR}/python)
  endforeach()
endif()
