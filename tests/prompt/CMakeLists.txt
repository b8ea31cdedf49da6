if(NOT TARGET gp_prompt)
  return()
endif()
gp_add_gtest(NAME prompt_test_register SOURCES test_register.cpp test_support.cpp LIBS gp_prompt LABELS unit)
