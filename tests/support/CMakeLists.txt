# The test suite's own rules: skipped cases show as skipped, and under CI=true a missing
# prerequisite (or a pytest that cannot be registered) is a failure.
add_executable(support_prerequisite_probe prerequisite_probe.cpp)
target_link_libraries(support_prerequisite_probe PRIVATE gp_gtest_main GTest::gtest gp_warnings)
target_include_directories(support_prerequisite_probe PRIVATE ${CMAKE_SOURCE_DIR}/tests)
gp_add_gtest(NAME support_prerequisite_test SOURCES test_prerequisite.cpp LIBS nlohmann_json::nlohmann_json LABELS unit
  TIMEOUT 120)
add_dependencies(support_prerequisite_test support_prerequisite_probe)
target_compile_definitions(support_prerequisite_test PRIVATE GP_CTEST="${CMAKE_CTEST_COMMAND}"
  GP_CMAKE="${CMAKE_COMMAND}" GP_BUILD_DIR="${CMAKE_BINARY_DIR}" GP_SKIP_REGEX="${GP_GTEST_SKIP_REGEX}"
  GP_PROBE="$<TARGET_FILE:support_prerequisite_probe>")
