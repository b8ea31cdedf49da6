if(NOT TARGET gp_io)
  return()
endif()
gp_add_gtest(NAME io_lerobot_test SOURCES test_lerobot.cpp LIBS gp_io LABELS unit)
