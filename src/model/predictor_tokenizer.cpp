#include "model/predictor_tokenizer.h"

#include <cctype>
#include <memory>

#include "model/tokenizer.h"

namespace gp::model {

NamedTokenizer make_instruction_tokenizer(const std::filesystem::path& dir) {
  bool has_bpe = false;
  if (!dir.empty())
    for (const char* f : {"vocab.json", "tokenizer.json", "bpe_simple_vocab_16e6.txt.gz"})
      has_bpe = has_bpe || std::filesystem::is_regular_file(dir / f);
  if (has_bpe) {
    auto tok = std::make_shared<ClipTokenizer>(ClipTokenizer::from_directory(dir));
    return {[tok](const std::string& text) { return tok->tokenize(text, kClipContextLength, false); },
            "clip-bpe"};
  }
  return {[](const std::string& text) {
            std::vector<std::int64_t> ids{49406};
            auto emit = [&ids](const std::string& word) {
              if (word.empty() || ids.size() >= 76) return;
              std::uint64_t h = 1469598103934665603ull;
              for (unsigned char c : word) h = (h ^ c) * 1099511628211ull;
              ids.push_back(1 + static_cast<std::int64_t>(h % 49405));
            };
            std::string word;
            for (unsigned char c : text) {
              if (std::isalnum(c)) {
                word.push_back(static_cast<char>(std::tolower(c)));
              } else {
                emit(word);
                word.clear();
                if (!std::isspace(c)) emit(std::string(1, static_cast<char>(c)));
              }
            }
            emit(word);
            ids.push_back(49407);
            return ids;
          },
          "word-fnv"};
}

}  // namespace gp::model
