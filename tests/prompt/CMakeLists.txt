if(NOT TARGET gp_prompt)
  return()
endif()
gp_add_gtest(NAME prompt_test_register SOURCES test_register.cpp test_support.cpp LIBS gp_prompt LABELS unit)
gp_add_gtest(NAME prompt_test_export SOURCES test_export.cpp test_support.cpp LIBS gp_prompt LABELS unit)
gp_add_pytest(NAME prompt_interop_lerobot SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_interop_lerobot.py LABELS interop)
gp_add_pytest(NAME prompt_sim_raw_cli SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_raw_cli.py LABELS unit)
if(TARGET gp_cue_check)
  gp_add_gtest(NAME prompt_test_cue_check_serve SOURCES test_cue_check_serve.cpp test_support.cpp LIBS gp_cue_check
    LABELS unit)
  gp_add_gtest(NAME prompt_test_cue_check_serve_gaze SOURCES test_cue_check_serve_gaze.cpp test_support.cpp
    LIBS gp_cue_check LABELS unit)
endif()
gp_add_pytest(NAME prompt_shards SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_shards.py LABELS unit)
