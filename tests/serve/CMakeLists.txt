if(NOT TARGET gp_serve_codec)
  return()
endif()
gp_add_gtest(NAME serve_msgpack_numpy_test SOURCES test_msgpack_numpy.cpp LIBS gp_serve_codec LABELS unit)
if(TARGET gp_serve)
  gp_add_gtest(NAME serve_processor_test SOURCES test_processor.cpp LIBS gp_serve LABELS unit)
  # Python peers: the real openpi-client as the robot, an upstream built from its codec.
  gp_add_pytest(NAME serve_interop SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_interop.py LABELS interop TIMEOUT 300)
  gp_add_pytest(NAME serve_load SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_load.py LABELS interop TIMEOUT 300)
  gp_add_pytest(NAME serve_load_full SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_load_full.py LABELS interop slow
                TIMEOUT 900)
endif()
