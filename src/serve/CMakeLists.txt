# gp_serve: openpi protocol (msgpack-numpy codec) and the websocket proxy. Needs Boost (Beast,
# Asio; header-only) and msgpack-cxx; the gaze cue comes from gp_runtime when that exists,
# position cues (core/cue.h) always.
if(NOT TARGET msgpack-cxx AND NOT TARGET msgpackc-cxx)
  # Debian's msgpack-cxx 4 installs its config as "msgpack" with target msgpackc-cxx.
  find_package(msgpack QUIET CONFIG)
endif()
if(TARGET msgpack-cxx)
  set(GP_MSGPACK_TARGET msgpack-cxx)
elseif(TARGET msgpackc-cxx)
  set(GP_MSGPACK_TARGET msgpackc-cxx)
else()
  message(WARNING "serve: msgpack-cxx not found; gp_serve is not built")
  return()
endif()
if(NOT Boost_FOUND)
  message(WARNING "serve: Boost not found; gp_serve is not built")
  return()
endif()

# The codec alone (no networking, no core algorithms).
add_library(gp_serve_codec STATIC msgpack_numpy.cpp)
target_include_directories(gp_serve_codec PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_serve_codec PUBLIC ${GP_MSGPACK_TARGET} PRIVATE gp_warnings)

add_library(gp_serve STATIC processor.cpp proxy.cpp)
target_include_directories(gp_serve PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_serve PUBLIC gp_serve_codec gp_core Boost::boost Threads::Threads PRIVATE gp_warnings)
if(TARGET gp_runtime)
  target_link_libraries(gp_serve PUBLIC gp_runtime)
  target_compile_definitions(gp_serve PUBLIC GP_HAVE_RUNTIME=1)
endif()
# GCC 12 reports -Wnull-dereference inside Asio's scheduler after inlining (not our code).
set_source_files_properties(proxy.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
