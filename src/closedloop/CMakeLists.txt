# gp_closedloop: the world's evaluation loop over the openpi protocol: the websocket client and
# policy server, the built-in policies (expert, zero) and the rollout runner.
if(NOT TARGET gp_serve OR NOT TARGET gp_sim OR NOT TARGET gp_analysis OR NOT TARGET gp_io)
  message(WARNING "closedloop: needs gp_serve, gp_sim, gp_analysis and gp_io; gp_closedloop is not built")
  return()
endif()
add_library(gp_closedloop STATIC ws_client.cpp policy_server.cpp policies.cpp rollout.cpp)
target_include_directories(gp_closedloop PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_closedloop PUBLIC gp_sim gp_serve_codec gp_analysis gp_io Boost::boost Threads::Threads
                      PRIVATE gp_warnings)
# serve/proxy.h is used only for its URL parser.
target_link_libraries(gp_closedloop PRIVATE gp_serve)
# A trained policy run behind policy-serve needs gp_policy (libtorch); only learned_policy.cpp sees it.
if(TARGET gp_policy)
  target_sources(gp_closedloop PRIVATE learned_policy.cpp)
  target_link_libraries(gp_closedloop PRIVATE gp_policy)
else()
  target_sources(gp_closedloop PRIVATE builtin_policy_factory.cpp)
endif()
set_source_files_properties(ws_client.cpp policy_server.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
