if(NOT TARGET gp_app)
  return()
endif()
gp_add_gtest(NAME app_benchmark_test SOURCES test_benchmark.cpp LIBS gp_app LABELS unit TIMEOUT 900)
