# gp_app: applications composed of the modules (the demo, the closed-loop benchmark).
if(NOT TARGET gp_policy OR NOT TARGET gp_closedloop)
  message(WARNING "app: needs gp_policy and gp_closedloop; gp_app is not built")
  return()
endif()
add_library(gp_app STATIC benchmark.cpp demo.cpp)
target_include_directories(gp_app PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_app PUBLIC gp_policy gp_closedloop gp_prompt gp_runtime gp_serve gp_sim gp_analysis gp_train
                      PRIVATE gp_warnings)
