#pragma once
// The instruction tokenizer of the predictor's text tower.
//
// make_instruction_tokenizer(dir): the CLIP BPE tokenizer (model/tokenizer.h) read from `dir`
// (vocab.json + merges.txt, tokenizer.json, or bpe_simple_vocab_16e6.txt.gz), ids
// [BOS] + BPE + [EOS] without padding. When `dir` holds none of these (only allowed for
// random-weight encoders, which need consistent ids, not CLIP's), a word-level stand-in is used:
// lower-case runs of letters/digits and single punctuation characters, each mapped by FNV-1a to
// [1, 49405], wrapped in 49406 / 49407. `name` says which ("clip-bpe" or "word-fnv"); run.json
// records it.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "model/predictor_run.h"

namespace gp::model {

struct NamedTokenizer {
  InstructionTokenizer tokenize;
  std::string name;
};

NamedTokenizer make_instruction_tokenizer(const std::filesystem::path& dir);

}  // namespace gp::model
