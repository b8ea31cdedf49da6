gp_add_gtest(NAME sim_generator_test SOURCES test_generator.cpp LIBS gp_sim LABELS unit TIMEOUT 120)
if(TARGET gp_io)
  gp_add_gtest(NAME sim_suite_test SOURCES test_suite.cpp LIBS gp_sim gp_io LABELS unit TIMEOUT 180)
endif()
