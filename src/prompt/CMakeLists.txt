# gp_prompt: dataset-level steps around pi0 fine-tuning — gaze registration of raw teleoperation
# recordings (register, make-raw) and prompted-dataset export with cue variants (export,
# cue-check). Needs gp_io (Arrow/Parquet, FFmpeg); skipped when gp_io is.
if(NOT TARGET gp_io)
  message(WARNING "gp_prompt skipped: needs gp_io")
  return()
endif()
file(GLOB GP_PROMPT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER GP_PROMPT_SOURCES EXCLUDE REGEX "cue_check_serve\\.cpp$")
add_library(gp_prompt STATIC ${GP_PROMPT_SOURCES})
target_include_directories(gp_prompt PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_prompt PUBLIC gp_core gp_io PRIVATE gp_warnings)

# gp_cue_check: the offline/online check through the real serve proxy (cue_check_serve.h); needs
# gp_serve (and gp_runtime for the gaze cue and the background worker).
if(TARGET gp_serve)
  add_library(gp_cue_check STATIC cue_check_serve.cpp)
  target_include_directories(gp_cue_check PUBLIC ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(gp_cue_check PUBLIC gp_prompt gp_serve Boost::boost Threads::Threads PRIVATE gp_warnings)
  set_source_files_properties(cue_check_serve.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
endif()
