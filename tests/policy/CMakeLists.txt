if(NOT TARGET gp_policy)
  return()
endif()
gp_add_gtest(NAME policy_test SOURCES test_policy.cpp LIBS gp_policy gp_sim gp_closedloop LABELS unit TIMEOUT 600)
