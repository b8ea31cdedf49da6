# Benchmarks: an OBJECT library linked into `gazeprompt` (`gazeprompt bench <suite>`).
# bench/<module>_bench.cpp is built when module gp_<module> exists.
set(GP_BENCH_SOURCES harness.cpp)
set(GP_BENCH_LIBS)
foreach(module core io model train runtime serve sim prompt analysis policy closedloop)
  if(TARGET gp_${module} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}_bench.cpp)
    list(APPEND GP_BENCH_SOURCES ${module}_bench.cpp)
    list(APPEND GP_BENCH_LIBS gp_${module})
  endif()
endforeach()
add_library(gp_bench OBJECT ${GP_BENCH_SOURCES})
target_include_directories(gp_bench PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_bench PUBLIC nlohmann_json::nlohmann_json gp_version ${GP_BENCH_LIBS} PRIVATE gp_warnings)
