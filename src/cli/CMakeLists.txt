# The `gazeprompt` program. Each <module>_<command>.cpp here self-registers one subcommand
# and is built when its module exists; the files are compiled straight into the executable
# so no static library can drop their registrations.
set(GP_CLI_SOURCES main.cpp bench.cpp)
set(GP_CLI_MODULES core io model train runtime serve sim prompt analysis policy closedloop app)
foreach(module ${GP_CLI_MODULES})
  if(TARGET gp_${module})
    file(GLOB module_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}_*.cpp)
    list(APPEND GP_CLI_SOURCES ${module_sources})
  endif()
endforeach()
add_executable(gazeprompt ${GP_CLI_SOURCES})
target_include_directories(gazeprompt PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR})
target_link_libraries(gazeprompt PRIVATE gp_version gp_bench CLI11::CLI11 gp_warnings)
foreach(module ${GP_CLI_MODULES})
  if(TARGET gp_${module})
    target_link_libraries(gazeprompt PRIVATE gp_${module})
  endif()
endforeach()
