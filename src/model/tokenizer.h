#pragma once
// The CLIP byte-level BPE tokenizer (openai CLIP simple_tokenizer / HF CLIPTokenizer), no torch.
//
// Pipeline (docs/model.md):
//  1. clean(): the subset of ftfy.fix_text that changes ordinary text (curly quotes -> straight,
//     Latin ligatures -> letters, fullwidth ASCII -> ASCII), whitespace runs (Python str.isspace)
//     -> one space, strip, Unicode lowercase (Python str.lower). Not done: NFC normalisation,
//     mojibake repair, HTML unescaping (inputs are assumed NFC; see docs/model.md).
//  2. pre-tokenise with the pattern
//     <\|startoftext\|>|<\|endoftext\|>|'s|'t|'re|'ve|'m|'ll|'d|[\p{L}]+|[\p{N}]|[^\s\p{L}\p{N}]+
//     matched by hand (letter/number classes from the Unicode tables in
//     tokenizer_unicode_tables.h); whitespace is dropped.
//  3. each pre-token's UTF-8 bytes -> byte-level symbols (bytes_to_unicode), last symbol gets
//     "</w>", merges applied lowest rank first, symbols looked up in the vocabulary.
//  4. tokenize(): [bos] + ids[:context_length - 2] + [eos], right-padded with pad_id to
//     context_length (HF CLIPTokenizer with padding="max_length", truncation=True).
//
// Text must be valid UTF-8 (else gp::UserError). Instances are immutable: all const methods
// are thread-safe.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace gp::model {

inline constexpr std::int64_t kClipContextLength = 77;

class ClipTokenizer {
 public:
  // vocab: symbol -> id; merges: pairs in rank order (rank 0 first).
  ClipTokenizer(std::unordered_map<std::string, std::int64_t> vocab,
                std::vector<std::pair<std::string, std::string>> merges, std::string what);

  // vocab.json + merges.txt (merges.txt's "#version" line skipped, lines kept up to the
  // 48,894 CLIP merges as both reference implementations do).
  static ClipTokenizer from_vocab_merges(const std::filesystem::path& vocab_json,
                                         const std::filesystem::path& merges_txt);
  // A tokenizers-library tokenizer.json (model.vocab, model.merges as "a b" or ["a","b"]).
  static ClipTokenizer from_tokenizer_json(const std::filesystem::path& path);
  // openai's bpe_simple_vocab_16e6.txt.gz (shipped inside open_clip); the vocabulary is built
  // the way both references do: 256 byte symbols, the same with "</w>", each merge, specials.
  static ClipTokenizer from_bpe_gz(const std::filesystem::path& path);
  // A CLIP model directory (find_clip_snapshot layout is not resolved here): vocab.json +
  // merges.txt, else tokenizer.json, else bpe_simple_vocab_16e6.txt.gz. UserError if none.
  static ClipTokenizer from_directory(const std::filesystem::path& dir);

  // Token ids for the text, without start/end tokens and without truncation.
  std::vector<std::int64_t> encode(std::string_view text) const;
  // [bos] + encode(text)[:context_length-2] + [eos] + pad_id ... (length context_length when
  // pad, else the unpadded length). attention_mask, when given, gets 1 per real token, 0 per pad.
  std::vector<std::int64_t> tokenize(std::string_view text, std::int64_t context_length = kClipContextLength,
                                     bool pad = true,
                                     std::vector<std::int64_t>* attention_mask = nullptr) const;
  // Inverse of encode (specials dropped, "</w>" -> space, trimmed); invalid UTF-8 -> U+FFFD.
  std::string decode(const std::vector<std::int64_t>& ids) const;

  std::int64_t bos_id() const { return bos_id_; }
  std::int64_t eos_id() const { return eos_id_; }
  std::int64_t pad_id() const { return pad_id_; }
  std::size_t vocab_size() const { return vocab_.size(); }

 private:
  std::vector<std::string> bpe(const std::string& symbols_utf8) const;
  std::unordered_map<std::string, std::int64_t> vocab_;
  std::vector<std::string> id_to_token_;
  std::unordered_map<std::string, std::int64_t> ranks_;  // "a b" -> rank
  std::int64_t bos_id_ = 0, eos_id_ = 0, pad_id_ = 0;
  std::string what_;
};

// Steps 1 and 2 exposed for tests: the cleaned text, and its pre-tokens (UTF-8).
std::string clip_clean_text(std::string_view text);
std::vector<std::string> clip_pretokenize(std::string_view cleaned);

}  // namespace gp::model
