# One GoogleTest executable per tests/core/test_*.cpp, named core_<stem>, label `unit`.
# test_png.cpp covers this module's PNG helpers (src/io/png.*) and `gazeprompt render`. It needs
# gp_io, which is defined after this directory, so its target is created at the end of the
# top-level configure (deferred call), and only when gp_io exists.
file(GLOB GP_CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${GP_CORE_TESTS})
  get_filename_component(stem ${source} NAME_WE)
  if(NOT stem STREQUAL "test_png")
    gp_add_gtest(NAME core_${stem} SOURCES ${source} LIBS gp_core LABELS unit TIMEOUT 120)
  endif()
endforeach()

function(gp_core_add_png_test)
  if(TARGET gp_io AND TARGET gazeprompt)
    find_package(PNG REQUIRED)
    gp_add_gtest(NAME core_test_png SOURCES ${GP_SOURCE_DIR_FOR_CORE_TESTS}/test_png.cpp
                 LIBS gp_io gp_core PNG::PNG LABELS unit TIMEOUT 120)
    add_dependencies(core_test_png gazeprompt)
  endif()
endfunction()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_png.cpp)
  set(GP_SOURCE_DIR_FOR_CORE_TESTS ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")
  cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL gp_core_add_png_test)
endif()
