if(NOT TARGET gp_closedloop)
  return()
endif()
gp_add_gtest(NAME closedloop_test SOURCES test_closedloop.cpp LIBS gp_closedloop gp_serve LABELS unit TIMEOUT 300)
gp_add_pytest(NAME closedloop_interop SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_closedloop_interop.py LABELS interop
              TIMEOUT 600)
gp_add_pytest(NAME closedloop_rollout_shard SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_rollout_shard.py LABELS unit
              TIMEOUT 300)
gp_add_pytest(NAME closedloop_rollout_errors SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_rollout_errors.py LABELS unit
              TIMEOUT 300)
