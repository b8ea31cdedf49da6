// labels: unit
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "model/tokenizer.h"
#include "support/prerequisite.h"

using namespace gp::model;

namespace {
using Strings = std::vector<std::string>;

// The venv's open_clip ships openai's merges file; empty path when the venv is absent.
std::filesystem::path bpe_file() {
  const std::filesystem::path python = GP_PYTHON;
  if (python.empty()) return {};
  const auto lib = python.parent_path().parent_path() / "lib";
  if (!std::filesystem::is_directory(lib)) return {};
  for (const auto& e : std::filesystem::directory_iterator(lib)) {
    const auto p = e.path() / "site-packages" / "open_clip" / "bpe_simple_vocab_16e6.txt.gz";
    if (std::filesystem::is_regular_file(p)) return p;
  }
  return {};
}
}  // namespace

TEST(ClipTokenizer, CleaningFollowsFtfySubsetWhitespaceAndLowercase) {
  EXPECT_EQ(clip_clean_text("  Pick UP\tthe\n\n red  Cube  "), "pick up the red cube");
  EXPECT_EQ(clip_clean_text("\u201cQuoted\u201d \u2018x\u2019"), "\"quoted\" 'x'");
  EXPECT_EQ(clip_clean_text("\uFB01ne \uFF21\uFF22\u3000c"), "fine ab c");
  EXPECT_EQ(clip_clean_text("\u00C9T\u00C9 \u0394\u0399\u0391 \u041C\u0418\u0420"),
            "\u00e9t\u00e9 \u03b4\u03b9\u03b1 \u043c\u0438\u0440");
  EXPECT_EQ(clip_clean_text(""), "");
  EXPECT_THROW(clip_clean_text("bad \xff byte"), gp::UserError);
  EXPECT_THROW(clip_clean_text("\xed\xa0\x80"), gp::UserError);  // a UTF-8-encoded surrogate
}

TEST(ClipTokenizer, PretokenizePattern) {
  EXPECT_EQ(clip_pretokenize("it's 2024, isn't it?!"),
            (Strings{"it", "'s", "2", "0", "2", "4", ",", "isn", "'t", "it", "?!"}));
  EXPECT_EQ(clip_pretokenize("we're i'll you'd i'm they've"),
            (Strings{"we", "'re", "i", "'ll", "you", "'d", "i", "'m", "they", "'ve"}));
  EXPECT_EQ(clip_pretokenize("a<|endoftext|>b !'s"), (Strings{"a", "<|endoftext|>", "b", "!'", "s"}));
  EXPECT_EQ(clip_pretokenize("caf\u00e9 \u6771\u4eac \u00bd\u2460 \U0001F600\U0001F600"),
            (Strings{"caf\u00e9", "\u6771\u4eac", "\u00bd", "\u2460", "\U0001F600\U0001F600"}));
}

TEST(ClipTokenizer, TinyVocabMergesAndPadding) {
  std::unordered_map<std::string, std::int64_t> vocab;
  std::int64_t next = 0;
  // 256 byte symbols (their printable mapping), then merged symbols and specials.
  auto sym = [](int b) {
    std::string s;
    char32_t cp = static_cast<char32_t>(b);
    if (!((b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) || (b >= 0xAE))) return std::string();
    if (cp < 0x80)
      s.push_back(static_cast<char>(cp));
    else {
      s.push_back(static_cast<char>(0xC0 | (cp >> 6)));
      s.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
    return s;
  };
  for (int b = 0; b < 256; ++b) {
    const auto s = sym(b);
    if (!s.empty()) vocab[s] = next++, vocab[s + "</w>"] = next++;
  }
  for (int n = 0; n < 68; ++n) {  // the non-printable bytes map to U+0100..U+0143
    const char32_t cp = 0x100 + n;
    std::string s{static_cast<char>(0xC0 | (cp >> 6)), static_cast<char>(0x80 | (cp & 0x3F))};
    vocab[s] = next++, vocab[s + "</w>"] = next++;
  }
  for (const char* s : {"ab", "ab</w>", "abc</w>", "c</w>"}) vocab[s] = next++;
  vocab["<|startoftext|>"] = next++;
  vocab["<|endoftext|>"] = next++;
  ClipTokenizer tok(vocab, {{"a", "b"}, {"ab", "c</w>"}}, "tiny");
  EXPECT_EQ(tok.encode("abc"), (std::vector<std::int64_t>{vocab["abc</w>"]}));
  EXPECT_EQ(tok.encode("abab"), (std::vector<std::int64_t>{vocab["ab"], vocab["a"], vocab["b</w>"]}));
  auto ids = tok.tokenize("abc", 6);
  EXPECT_EQ(ids, (std::vector<std::int64_t>{tok.bos_id(), vocab["abc</w>"], tok.eos_id(), tok.eos_id(),
                                            tok.eos_id(), tok.eos_id()}));
  std::vector<std::int64_t> mask;
  ids = tok.tokenize("a b c d e f g", 5, true, &mask);
  EXPECT_EQ(ids.size(), 5u);
  EXPECT_EQ(ids.back(), tok.eos_id());
  EXPECT_EQ(mask, (std::vector<std::int64_t>{1, 1, 1, 1, 1}));
  EXPECT_EQ(tok.decode(tok.encode("abab abc")), "abab abc");
}

TEST(ClipTokenizer, RealMergesFromOpenClip) {
  const auto path = bpe_file();
  GP_REQUIRE(!path.empty(),
             "open_clip's bpe_simple_vocab_16e6.txt.gz in the Python environment (GP_PYTHON=" GP_PYTHON ")");
  const auto tok = ClipTokenizer::from_bpe_gz(path);
  EXPECT_EQ(tok.vocab_size(), 49408u);
  EXPECT_EQ(tok.bos_id(), 49406);
  EXPECT_EQ(tok.eos_id(), 49407);
  // Reference ids from transformers' CLIPTokenizer (see test_tokenizer_parity.py for the
  // comparison on many strings).
  EXPECT_EQ(tok.tokenize("a photo of a cat", 77, false),
            (std::vector<std::int64_t>{49406, 320, 1125, 539, 320, 2368, 49407}));
  const std::string text = "Pick up the red cube, and put it in the box!";
  EXPECT_EQ(tok.decode(tok.encode(text)), "pick up the red cube , and put it in the box !");
  std::string long_text;
  for (int i = 0; i < 100; ++i) long_text += "cat ";
  const auto ids = tok.tokenize(long_text);
  EXPECT_EQ(ids.size(), 77u);
  EXPECT_EQ(ids[75], 2368);
  EXPECT_EQ(ids[76], 49407);
  EXPECT_EQ(tok.tokenize("", 77, false), (std::vector<std::int64_t>{49406, 49407}));
  EXPECT_THROW(ClipTokenizer::from_bpe_gz(path.parent_path() / "no_such.gz"), gp::UserError);
}
