# Whole-program tests of the `gazeprompt` CLI (module tests live in tests/<module>/).
file(GLOB GP_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.py)
foreach(script ${GP_CLI_TESTS})
  get_filename_component(stem ${script} NAME_WE)
  gp_add_pytest(NAME cli_${stem} SCRIPT ${script} LABELS unit)
endforeach()
add_subdirectory(support)
# docs/architecture.md's include and link rules (tests/test_architecture.py).
if(TARGET gazeprompt)
  gp_add_pytest(NAME architecture_rules SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_architecture.py LABELS unit)
endif()
# The datatrove scale-out pipeline (scripts/datatrove_gazeprompt.py), in its own environment.
if(TARGET gazeprompt)
  gp_add_pytest(NAME scale_datatrove SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/scale/test_datatrove.py LABELS unit
                TIMEOUT 600 NEEDS_DATATROVE)
endif()

# Every C++ file of the project is clang-formatted (.clang-format); scripts/format.sh fixes it.
add_test(NAME format_check COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/format.sh --check)
set_tests_properties(format_check PROPERTIES LABELS unit)
