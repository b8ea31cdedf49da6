# gp_add_gtest(NAME name SOURCES files... LIBS targets... LABELS labels... [TIMEOUT s])
# One GoogleTest executable registered as one CTest test, labelled unit|model|interop|slow|gpu.
include(GoogleTest)
function(gp_add_gtest)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main gp_warnings)
  target_compile_definitions(${T_NAME} PRIVATE GP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    GP_PYTHON="${GP_PYTHON}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "GP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;GP_PYTHON=${GP_PYTHON}")
endfunction()

# gp_add_pytest(NAME name SCRIPT file LABELS labels... [TIMEOUT s] [NEEDS_LEROBOT03]): a Python
# test run with the setup environment's interpreter against the built binaries (interop with
# real peers). NEEDS_LEROBOT03: it also calls lerobot 0.3.2's interpreter (GP_PYTHON_LEROBOT03);
# without that environment the test is not registered (a configure warning says so).
function(gp_add_pytest)
  cmake_parse_arguments(T "NEEDS_LEROBOT03" "NAME;SCRIPT;TIMEOUT" "LABELS" ${ARGN})
  if(GP_PYTHON STREQUAL "")
    message(WARNING "no GP_VENV: skipping ${T_NAME}")
    return()
  endif()
  if(T_NEEDS_LEROBOT03 AND GP_PYTHON_LEROBOT03 STREQUAL "")
    message(WARNING "no GP_VENV_LEROBOT03: skipping ${T_NAME}")
    return()
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  add_test(NAME ${T_NAME} COMMAND ${GP_PYTHON} -m pytest -q -x -p no:cacheprovider ${T_SCRIPT})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "GP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;GP_SOURCE_DIR=${CMAKE_SOURCE_DIR};GP_PYTHON_LEROBOT03=${GP_PYTHON_LEROBOT03};HF_HUB_OFFLINE=1;TOKENIZERS_PARALLELISM=false")
endfunction()
