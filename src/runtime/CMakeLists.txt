# gp_runtime: the streaming gaze predictor, the background cue worker and the cue factory.
# Needs gp_model (libtorch); without it the proxy still builds with position cues.
if(NOT TARGET gp_model)
  message(STATUS "runtime: gp_model (libtorch) not built; gp_runtime is skipped")
  return()
endif()
add_library(gp_runtime STATIC streaming_predictor.cpp gaze_cue.cpp async_cue.cpp cue_factory.cpp)
target_include_directories(gp_runtime PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_runtime PUBLIC gp_model gp_core Threads::Threads PRIVATE gp_warnings)
