# Regenerates build/generated/gp_version.cpp at every build, rewriting it only when the
# commit changes, so `gazeprompt --version` names the commit the binary was built from.
set(GP_VERSION_CPP ${CMAKE_BINARY_DIR}/generated/gp_version.cpp)
add_custom_target(gp_version_gen
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${GP_VERSION_CPP}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/WriteVersion.cmake
  BYPRODUCTS ${GP_VERSION_CPP}
  COMMENT "" VERBATIM)
add_library(gp_version STATIC ${GP_VERSION_CPP})
add_dependencies(gp_version gp_version_gen)
target_include_directories(gp_version PUBLIC ${CMAKE_SOURCE_DIR}/src)
