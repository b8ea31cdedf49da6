if(NOT TARGET gp_runtime)
  return()
endif()
gp_add_gtest(NAME runtime_streaming_test SOURCES test_streaming.cpp LIBS gp_runtime LABELS model)
gp_add_gtest(NAME runtime_async_cue_test SOURCES test_async_cue.cpp LIBS gp_runtime LABELS unit)
# CUDA against CPU and the CUDA bench (label gpu: skipped without a device, failed with
# GP_REQUIRE_GPU set; scripts/gpu-check.sh).
gp_add_gtest(NAME runtime_gpu_test SOURCES test_gpu.cpp LIBS gp_runtime LABELS gpu TIMEOUT 600)
