# Benchmarks: the `gazeprompt-bench` program (`gazeprompt bench <suite>` forwards to it).
# bench/<module>_bench.cpp is built when module gp_<module> exists.
set(GP_BENCH_SOURCES harness.cpp)
set(GP_BENCH_LIBS)
foreach(module core io model train runtime serve sim prompt analysis policy closedloop app)
  if(TARGET gp_${module} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}_bench.cpp)
    list(APPEND GP_BENCH_SOURCES ${module}_bench.cpp)
    list(APPEND GP_BENCH_LIBS gp_${module})
  endif()
endforeach()
if(TARGET gp_app)
  list(APPEND GP_BENCH_LIBS gp_app)  # train_bench uses the demo's configuration
endif()
add_library(gp_bench OBJECT ${GP_BENCH_SOURCES})
target_include_directories(gp_bench PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_bench PUBLIC nlohmann_json::nlohmann_json gp_version ${GP_BENCH_LIBS} PRIVATE gp_warnings)
add_executable(gazeprompt-bench main.cpp)
target_link_libraries(gazeprompt-bench PRIVATE gp_bench gp_core CLI11::CLI11 gp_warnings)
