# gp_policy: the closed-loop benchmark's visuomotor behaviour-cloning policy, its data loader,
# trainer and runner (needs gp_train for the text tower, the split and the sampler, gp_prompt for
# the aux-loss gaze targets, gp_runtime for device parsing).
if(NOT TARGET gp_train OR NOT TARGET gp_io OR NOT TARGET gp_prompt OR NOT TARGET gp_runtime)
  message(WARNING "policy: needs gp_train, gp_io, gp_prompt and gp_runtime; gp_policy is not built")
  return()
endif()
add_library(gp_policy STATIC policy_model.cpp policy_data.cpp policy_train.cpp policy_run.cpp policy_attention.cpp)
target_include_directories(gp_policy PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_policy PUBLIC gp_train gp_model gp_io gp_core PRIVATE gp_prompt gp_runtime gp_warnings)
