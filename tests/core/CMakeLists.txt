# One GoogleTest executable per tests/core/test_*.cpp, named core_<stem>, label `unit`.
file(GLOB GP_CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${GP_CORE_TESTS})
  get_filename_component(stem ${source} NAME_WE)
  gp_add_gtest(NAME core_${stem} SOURCES ${source} LIBS gp_core LABELS unit TIMEOUT 120)
endforeach()
