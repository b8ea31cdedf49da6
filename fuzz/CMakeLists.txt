# Fuzz targets for every parser of outside input (fuzz/README.md). Each fuzz_<name>.cpp defines
# LLVMFuzzerTestOneInput. Always built: <name>_replay, the target linked with replay_main.cpp
# and the normal compiler, run by ctest on the committed seed corpus corpus/<name>/ (label
# unit), so CI needs no clang. With -DGP_FUZZ=ON and clang: fuzz_<name> linked with libFuzzer,
# ASan and UBSan (scripts/fuzz.sh).
option(GP_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(GP_FUZZ_TARGETS)
# gp_fuzz_target(NAME [SOURCES parser sources compiled in] LIBS libraries): parsers whose own
# library needs libtorch (model, serve) are compiled in from their torch-free sources.
function(gp_fuzz_target name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  foreach(l ${F_LIBS})
    if(NOT TARGET ${l})
      return()
    endif()
  endforeach()
  set(GP_FUZZ_TARGETS ${GP_FUZZ_TARGETS} ${name} PARENT_SCOPE)
  add_executable(${name}_replay fuzz_${name}.cpp replay_main.cpp ${F_SOURCES})
  target_link_libraries(${name}_replay PRIVATE ${F_LIBS} gp_warnings)
  target_include_directories(${name}_replay PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  if(GP_BUILD_TESTS)
    add_test(NAME fuzz_${name}_replay COMMAND ${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_${name}_replay PROPERTIES LABELS unit TIMEOUT 120
      ENVIRONMENT "GP_CLIP_BPE_GZ=${GP_CLIP_BPE_GZ}")
  endif()
  if(GP_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp ${F_SOURCES})
    target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS})
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endfunction()
# The tokenizer target's replay uses the real CLIP vocabulary when the Python environment has it.
set(GP_CLIP_BPE_GZ "")
if(GP_SITE_PACKAGES AND EXISTS ${GP_SITE_PACKAGES}/open_clip/bpe_simple_vocab_16e6.txt.gz)
  set(GP_CLIP_BPE_GZ ${GP_SITE_PACKAGES}/open_clip/bpe_simple_vocab_16e6.txt.gz)
endif()
set(src ${CMAKE_SOURCE_DIR}/src)
find_package(ZLIB)
gp_fuzz_target(safetensors SOURCES ${src}/model/safetensors.cpp LIBS gp_core nlohmann_json::nlohmann_json)
gp_fuzz_target(tokenizer SOURCES ${src}/model/tokenizer.cpp LIBS gp_core nlohmann_json::nlohmann_json ZLIB::ZLIB)
gp_fuzz_target(msgpack_request SOURCES ${src}/serve/processor.cpp LIBS gp_serve_codec gp_core)
gp_fuzz_target(lerobot_meta LIBS gp_io)
gp_fuzz_target(calibration LIBS gp_prompt)
gp_fuzz_target(raw_recording LIBS gp_prompt)
gp_fuzz_target(rollouts LIBS gp_analysis)
gp_fuzz_target(npy LIBS gp_analysis)
message(STATUS "fuzz targets: ${GP_FUZZ_TARGETS}")
