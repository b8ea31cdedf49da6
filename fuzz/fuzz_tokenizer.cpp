// The CLIP tokenizer's input text (model/tokenizer.h): cleaning, pre-tokenisation and BPE with
// the real vocabulary when GP_CLIP_BPE_GZ names bpe_simple_vocab_16e6.txt.gz (the replay test
// sets it), else cleaning and pre-tokenisation only.
#include <cstdlib>
#include <memory>

#include "core/error.h"
#include "fuzz_common.h"
#include "model/tokenizer.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::unique_ptr<gp::model::ClipTokenizer> tok =
      []() -> std::unique_ptr<gp::model::ClipTokenizer> {
    const char* p = std::getenv("GP_CLIP_BPE_GZ");
    if (p == nullptr) return nullptr;
    return std::make_unique<gp::model::ClipTokenizer>(gp::model::ClipTokenizer::from_bpe_gz(p));
  }();
  const auto text = gp::fuzz::as_text(data, size);
  try {
    (void)gp::model::clip_pretokenize(gp::model::clip_clean_text(text));
    if (tok) {
      const auto ids = tok->encode(text);
      (void)tok->decode(ids);
    }
  } catch (const gp::UserError&) {
  }
  return 0;
}
