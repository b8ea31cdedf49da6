// `gazeprompt tokenize`: prints the CLIP token ids (77, padded) of each text as a JSON array.
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/command.h"
#include "model/checkpoint.h"
#include "model/tokenizer.h"

namespace {

struct Options {
  std::string clip;
  std::vector<std::string> texts;
  bool no_pad = false;
};

int run_tokenize(const Options& o) {
  const std::filesystem::path given = o.clip;
  bool has_files = false;
  for (const char* f : {"vocab.json", "tokenizer.json", "bpe_simple_vocab_16e6.txt.gz"}) {
    has_files = has_files || std::filesystem::is_regular_file(given / f);
  }
  const auto dir = has_files ? given : gp::model::find_clip_snapshot(given);
  const auto tok = gp::model::ClipTokenizer::from_directory(dir);
  for (const auto& text : o.texts) {
    const auto ids = tok.tokenize(text, gp::model::kClipContextLength, !o.no_pad);
    std::printf("%s\n", nlohmann::json(ids).dump().c_str());
  }
  return 0;
}

const bool registered = gp::cli::register_command(
    "tokenize", "Print the CLIP BPE token ids of a text as JSON", [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--clip", o->clip,
                     "dir with vocab.json+merges.txt, tokenizer.json or bpe_simple_vocab_16e6.txt.gz")
          ->required();
      app.add_option("text", o->texts, "the text (several: one JSON array per line)")->required();
      app.add_flag("--no-pad", o->no_pad, "stop at the end-of-text token instead of padding to 77");
      return [o] { return run_tokenize(*o); };
    });

}  // namespace
