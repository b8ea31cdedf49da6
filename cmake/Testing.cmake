# gp_add_gtest(NAME name SOURCES files... LIBS targets... LABELS labels... [TIMEOUT s])
# One GoogleTest executable registered as one CTest test, labelled unit|model|interop|slow|gpu.
# A binary whose cases were skipped (GTEST_SKIP, GP_REQUIRE) and none failed is reported as
# skipped by CTest, not passed; one with a failure fails. The marker line comes from the shared
# main (tests/support/gtest_main.cpp): CTest's SKIP_REGULAR_EXPRESSION overrides a non-zero
# exit, so it cannot match GoogleTest's own "[  SKIPPED ]" lines, which a failing run prints
# too. Under CI=true a missing prerequisite fails instead (tests/support/prerequisite.h).
# gp_gtest_properties(test) gives the same skip rule to a test added with add_test directly.
include(GoogleTest)
set(GP_GTEST_SKIP_REGEX "gazeprompt-gtest: [0-9]+ skipped, 0 failed")
if(TARGET GTest::gtest AND NOT TARGET gp_gtest_main)
  add_library(gp_gtest_main STATIC ${CMAKE_SOURCE_DIR}/tests/support/gtest_main.cpp)
  target_link_libraries(gp_gtest_main PUBLIC GTest::gtest PRIVATE gp_warnings)
endif()
if("$ENV{CI}" STREQUAL "true")
  set(GP_CI ON)
else()
  set(GP_CI OFF)
endif()
function(gp_gtest_properties test)
  set_tests_properties(${test} PROPERTIES SKIP_REGULAR_EXPRESSION "${GP_GTEST_SKIP_REGEX}")
endfunction()
function(gp_add_gtest)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} gp_gtest_main GTest::gtest gp_warnings)
  target_include_directories(${T_NAME} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${T_NAME} PRIVATE GP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    GP_PYTHON="${GP_PYTHON}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "GP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;GP_PYTHON=${GP_PYTHON}")
  gp_gtest_properties(${T_NAME})
endfunction()

# gp_add_pytest(NAME name SCRIPT file LABELS labels... [TIMEOUT s] [PYTHONPATH dir] [NEEDS_LEROBOT03]
# [NEEDS_DATATROVE]): a Python test run with the setup environment's interpreter against the built
# binaries (interop with real peers); PYTHONPATH: a directory it imports from (the built Python
# package). Without GP_VENV the test is not registered: a warning, or a configure error
# under CI=true. NEEDS_LEROBOT03: it also calls lerobot 0.3.2's interpreter (GP_PYTHON_LEROBOT03);
# NEEDS_DATATROVE: datatrove's (GP_PYTHON_DATATROVE). Without that environment the test is not
# registered (a configure warning says so; a configure error under CI=true).
function(gp_add_pytest)
  cmake_parse_arguments(T "NEEDS_LEROBOT03;NEEDS_DATATROVE" "NAME;SCRIPT;TIMEOUT;PYTHONPATH" "LABELS" ${ARGN})
  if(GP_PYTHON STREQUAL "")
    if(GP_CI)
      message(FATAL_ERROR "CI=true but no GP_VENV (scripts/setup.sh's Python environment): "
                          "cannot register the pytest ${T_NAME}")
    endif()
    message(WARNING "no GP_VENV: skipping ${T_NAME}")
    return()
  endif()
  foreach(side LEROBOT03 DATATROVE)
    if(T_NEEDS_${side} AND GP_PYTHON_${side} STREQUAL "")
      if(GP_CI)
        message(FATAL_ERROR "CI=true but no GP_VENV_${side} (a scripts/setup.sh environment): "
                            "cannot register the pytest ${T_NAME}")
      endif()
      message(WARNING "no GP_VENV_${side}: skipping ${T_NAME}")
      return()
    endif()
  endforeach()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  add_test(NAME ${T_NAME} COMMAND ${GP_PYTHON} -m pytest -q -x -p no:cacheprovider ${T_SCRIPT})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "GP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;GP_SOURCE_DIR=${CMAKE_SOURCE_DIR};GP_PYTHON_LEROBOT03=${GP_PYTHON_LEROBOT03};GP_PYTHON_DATATROVE=${GP_PYTHON_DATATROVE};HF_HUB_OFFLINE=1;TOKENIZERS_PARALLELISM=false")
  if(T_PYTHONPATH)
    set_property(TEST ${T_NAME} APPEND PROPERTY ENVIRONMENT "PYTHONPATH=${T_PYTHONPATH}")
  endif()
endfunction()
