# gp_runtime: the streaming gaze predictor, the background cue worker and the cue factory.
# Needs gp_model (libtorch); without it the proxy still builds with position cues.
if(NOT TARGET gp_model)
  message(STATUS "runtime: gp_model (libtorch) not built; gp_runtime is skipped")
  return()
endif()
add_library(gp_runtime STATIC streaming_predictor.cpp gaze_cue.cpp async_cue.cpp cue_factory.cpp cuda_graph.cpp)
# CUDA graphs (cuda_graph.cpp) need libtorch's CUDA libraries and the CUDA runtime headers of the
# same CUDA version: the nvidia-cuda-runtime wheel that the torch wheel depends on.
set(GP_CUDA_RUNTIME_INCLUDE ${GP_TORCH_DIR}/../nvidia/cuda_runtime/include)
file(GLOB GP_CUDART_LIB ${GP_TORCH_DIR}/../nvidia/cuda_runtime/lib/libcudart.so.*)
if(GP_TORCH_CUDA_LIB AND GP_C10_CUDA_LIB AND EXISTS ${GP_CUDA_RUNTIME_INCLUDE}/cuda_runtime_api.h AND GP_CUDART_LIB)
  list(GET GP_CUDART_LIB 0 GP_CUDART_LIB)
  # c10's inline CUDA guard code calls the runtime directly: link the copy libtorch loads.
  target_link_libraries(gp_runtime PRIVATE ${GP_CUDART_LIB})
  set_source_files_properties(cuda_graph.cpp PROPERTIES COMPILE_DEFINITIONS GP_CUDA_GRAPHS=1
    COMPILE_OPTIONS "-isystem;${GP_CUDA_RUNTIME_INCLUDE}")
  message(STATUS "runtime: CUDA graphs built (CUDA runtime headers: ${GP_CUDA_RUNTIME_INCLUDE})")
else()
  message(STATUS "runtime: CUDA graphs not built (no CUDA libtorch or no CUDA runtime headers)")
endif()
target_include_directories(gp_runtime PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_runtime PUBLIC gp_model gp_core Threads::Threads PRIVATE gp_warnings)
