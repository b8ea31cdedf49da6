# gp_train: feature cache, samplers, trainer, evaluation of the gaze predictor (needs gp_model).
file(GLOB GP_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gp_train STATIC ${GP_TRAIN_SOURCES})
target_include_directories(gp_train PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_train PUBLIC gp_model gp_io gp_core gp_json gp_version PRIVATE gp_warnings)
if(GP_SITE_PACKAGES AND EXISTS ${GP_SITE_PACKAGES}/open_clip/bpe_simple_vocab_16e6.txt.gz)
  target_compile_definitions(gp_train PRIVATE GP_OPEN_CLIP_BPE="${GP_SITE_PACKAGES}/open_clip/bpe_simple_vocab_16e6.txt.gz")
endif()
# libtorch.so from the wheel exports its own (broken for us) copies of std::filesystem symbols;
# put libstdc++ first in DT_NEEDED so every binary using gp_train resolves them to libstdc++.
target_link_options(gp_train INTERFACE "LINKER:--push-state,--no-as-needed" "-lstdc++" "LINKER:--pop-state")
