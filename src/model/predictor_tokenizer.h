#pragma once
// The instruction tokenizer the predictor's text tower uses.
//
// INTERIM: until the project's CLIP BPE tokenizer (model/tokenizer.h, engineer "model") is on
// main, this is a word-level stand-in: lower-case, split into runs of letters/digits and single
// punctuation characters, each word mapped by FNV-1a to an id in [1, 49405], wrapped in
// BOS 49406 / EOS 49407. Same words -> same ids, so random-weight (tiny) encoders train and
// evaluate consistently; it does NOT reproduce real CLIP ids, so real ViT-B/16 weights need the
// BPE tokenizer. `dir` (a CLIP snapshot with vocab.json + merges.txt) is accepted for the BPE
// switch-over and ignored until then. run.json records "tokenizer" so runs are not mixed.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "model/predictor_run.h"

namespace gp::model {

inline constexpr const char* kInstructionTokenizerName = "interim-word-fnv";

InstructionTokenizer make_instruction_tokenizer(const std::filesystem::path& dir);

}  // namespace gp::model
