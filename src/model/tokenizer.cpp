#include "model/tokenizer.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <climits>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/json_file.h"
#include "model/tokenizer_unicode_tables.h"

namespace gp::model {
namespace {

namespace ut = unicode_tables;
constexpr std::size_t kClipMerges = 49152 - 256 - 2;  // merges.txt lines kept after "#version"

template <std::size_t N>
bool in_ranges(const ut::CodeRange (&table)[N], char32_t cp) {
  auto it = std::upper_bound(std::begin(table), std::end(table), static_cast<std::uint32_t>(cp),
                             [](std::uint32_t v, const ut::CodeRange& r) { return v < r.lo; });
  return it != std::begin(table) && cp <= (it - 1)->hi;
}

bool is_letter(char32_t cp) { return in_ranges(ut::kLetters, cp); }
bool is_number(char32_t cp) { return in_ranges(ut::kNumbers, cp); }
bool is_space(char32_t cp) { return in_ranges(ut::kSpaces, cp); }

void append_utf8(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out.push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

// Strict UTF-8 decoder (no overlongs, no surrogates, <= U+10FFFF). Returns false on error;
// with `lenient`, bad bytes decode to U+FFFD instead.
bool decode_utf8(std::string_view s, std::u32string& out, bool lenient = false) {
  out.clear();
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    char32_t cp = 0;
    int extra = 0;
    char32_t min = 0;
    if (c < 0x80) {
      cp = c;
    } else if ((c & 0xE0) == 0xC0) {
      cp = c & 0x1F, extra = 1, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      cp = c & 0x0F, extra = 2, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      cp = c & 0x07, extra = 3, min = 0x10000;
    } else {
      if (!lenient) return false;
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    bool ok = extra == 0 || i + static_cast<std::size_t>(extra) < s.size();
    for (int k = 1; ok && k <= extra; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) ok = false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if (ok && extra > 0 && (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))) ok = false;
    if (!ok) {
      if (!lenient) return false;
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    out.push_back(cp);
    i += 1 + extra;
  }
  return true;
}

std::u32string decode_or_throw(std::string_view s) {
  std::u32string out;
  if (!decode_utf8(s, out)) throw UserError("tokenizer: text is not valid UTF-8");
  return out;
}

void append_lower(std::u32string& out, char32_t cp) {
  if (cp < 0x80) {
    out.push_back(cp >= 'A' && cp <= 'Z' ? cp + 32 : cp);
    return;
  }
  auto it = std::lower_bound(std::begin(ut::kLower), std::end(ut::kLower), static_cast<std::uint32_t>(cp),
                             [](const ut::LowerMap& m, std::uint32_t v) { return m.from < v; });
  if (it != std::end(ut::kLower) && it->from == cp) {
    out.push_back(it->to0);
    if (it->to1) out.push_back(it->to1);
  } else {
    out.push_back(cp);
  }
}

// The ftfy.fix_text replacements that apply to well-formed text (see the header).
void append_fixed(std::u32string& out, char32_t cp) {
  if (cp == 0x02BC || (cp >= 0x2018 && cp <= 0x201B)) {
    out.push_back('\'');
  } else if (cp >= 0x201C && cp <= 0x201F) {
    out.push_back('"');
  } else if (cp >= 0xFF01 && cp <= 0xFF5E) {
    out.push_back(cp - 0xFEE0);
  } else if (cp == 0x3000) {
    out.push_back(' ');
  } else {
    static const std::array<std::pair<char32_t, std::u32string_view>, 23> kLigatures{{{0x0132, U"IJ"},
                                                                                      {0x0133, U"ij"},
                                                                                      {0x0149, U"\u02BCn"},
                                                                                      {0x01F1, U"DZ"},
                                                                                      {0x01F2, U"Dz"},
                                                                                      {0x01F3, U"dz"},
                                                                                      {0x01C4, U"D\u017D"},
                                                                                      {0x01C5, U"D\u017E"},
                                                                                      {0x01C6, U"d\u017E"},
                                                                                      {0x01C7, U"LJ"},
                                                                                      {0x01C8, U"Lj"},
                                                                                      {0x01C9, U"lj"},
                                                                                      {0x01CA, U"NJ"},
                                                                                      {0x01CB, U"Nj"},
                                                                                      {0x01CC, U"nj"},
                                                                                      {0xFB00, U"ff"},
                                                                                      {0xFB01, U"fi"},
                                                                                      {0xFB02, U"fl"},
                                                                                      {0xFB03, U"ffi"},
                                                                                      {0xFB04, U"ffl"},
                                                                                      {0xFB05, U"\u017Ft"},
                                                                                      {0xFB06, U"st"},
                                                                                      {0, U""}}};
    for (const auto& [from, to] : kLigatures) {
      if (from == cp) {
        out.append(to);
        return;
      }
    }
    out.push_back(cp);
  }
}

std::string to_utf8(std::u32string_view s) {
  std::string out;
  for (char32_t cp : s) append_utf8(out, cp);
  return out;
}

// openai's bytes_to_unicode: printable bytes map to themselves, the rest to 256 + n.
const std::array<char32_t, 256>& byte_encoder() {
  static const std::array<char32_t, 256> table = [] {
    std::array<char32_t, 256> t{};
    std::array<bool, 256> direct{};
    for (int b = '!'; b <= '~'; ++b) direct[b] = true;
    for (int b = 0xA1; b <= 0xAC; ++b) direct[b] = true;
    for (int b = 0xAE; b <= 0xFF; ++b) direct[b] = true;
    char32_t n = 0;
    for (int b = 0; b < 256; ++b) t[b] = direct[b] ? static_cast<char32_t>(b) : 256 + n++;
    return t;
  }();
  return table;
}

std::string read_gz(const std::filesystem::path& path) {
  gzFile f = gzopen(path.string().c_str(), "rb");
  if (!f) throw UserError(path.string() + ": cannot open");
  std::string out;
  char buf[1 << 16];
  int n = 0;
  while ((n = gzread(f, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  int err = 0;
  const char* msg = gzerror(f, &err);
  const bool bad = n < 0 || (err != Z_OK && err != Z_STREAM_END);
  const std::string why = bad ? std::string(msg ? msg : "read error") : "";
  gzclose(f);
  if (bad) throw UserError(path.string() + ": corrupt gzip data (" + why + ")");
  return out;
}

// Merge lines of merges.txt / the bpe file: skip the first (#version) line, keep kClipMerges.
std::vector<std::pair<std::string, std::string>> parse_merge_lines(const std::string& text,
                                                                   const std::string& what) {
  std::vector<std::pair<std::string, std::string>> merges;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  std::size_t lineno = 1;
  while (merges.size() < kClipMerges && std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto sp = line.find(' ');
    if (sp == std::string::npos || sp == 0 || sp + 1 >= line.size() ||
        line.find(' ', sp + 1) != std::string::npos) {
      throw UserError(what + ": line " + std::to_string(lineno) + " is not a merge 'a b': '" + line + "'");
    }
    merges.emplace_back(line.substr(0, sp), line.substr(sp + 1));
  }
  return merges;
}

}  // namespace

std::string clip_clean_text(std::string_view text) {
  const auto in = decode_or_throw(text);
  std::u32string fixed;
  for (char32_t cp : in) append_fixed(fixed, cp);
  std::u32string ws;
  bool pending_space = false;
  for (char32_t cp : fixed) {
    if (is_space(cp)) {
      pending_space = !ws.empty();
      continue;
    }
    if (pending_space) ws.push_back(' ');
    pending_space = false;
    ws.push_back(cp);
  }
  std::u32string lower;
  for (char32_t cp : ws) append_lower(lower, cp);
  return to_utf8(lower);
}

std::vector<std::string> clip_pretokenize(std::string_view cleaned) {
  const auto s = decode_or_throw(cleaned);
  std::vector<std::string> out;
  const std::size_t n = s.size();
  auto starts_with = [&](std::size_t i, std::u32string_view lit) {
    return s.compare(i, lit.size(), lit) == 0;
  };
  std::size_t i = 0;
  while (i < n) {
    const char32_t c = s[i];
    std::size_t len = 0;
    if (starts_with(i, U"<|startoftext|>")) {
      len = 15;
    } else if (starts_with(i, U"<|endoftext|>")) {
      len = 13;
    } else if (c == '\'' && i + 1 < n && (s[i + 1] == 's' || s[i + 1] == 't')) {
      len = 2;
    } else if (c == '\'' && (starts_with(i, U"'re") || starts_with(i, U"'ve"))) {
      len = 3;
    } else if (c == '\'' && i + 1 < n && s[i + 1] == 'm') {
      len = 2;
    } else if (c == '\'' && starts_with(i, U"'ll")) {
      len = 3;
    } else if (c == '\'' && i + 1 < n && s[i + 1] == 'd') {
      len = 2;
    } else if (is_letter(c)) {
      len = 1;
      while (i + len < n && is_letter(s[i + len])) ++len;
    } else if (is_number(c)) {
      len = 1;
    } else if (!is_space(c)) {
      len = 1;
      while (i + len < n && !is_space(s[i + len]) && !is_letter(s[i + len]) && !is_number(s[i + len])) ++len;
    } else {
      ++i;
      continue;
    }
    out.push_back(to_utf8(s.substr(i, len)));
    i += len;
  }
  return out;
}

ClipTokenizer::ClipTokenizer(std::unordered_map<std::string, std::int64_t> vocab,
                             std::vector<std::pair<std::string, std::string>> merges, std::string what)
    : vocab_(std::move(vocab)), what_(std::move(what)) {
  std::int64_t max_id = -1;
  for (const auto& [tok, id] : vocab_) {
    if (id < 0 || id > INT32_MAX)
      throw UserError(what_ + ": token '" + tok + "' has a bad id " + std::to_string(id));
    max_id = std::max(max_id, id);
  }
  id_to_token_.assign(static_cast<std::size_t>(max_id + 1), std::string());
  for (const auto& [tok, id] : vocab_) id_to_token_[static_cast<std::size_t>(id)] = tok;
  for (std::size_t r = 0; r < merges.size(); ++r) {
    ranks_.emplace(merges[r].first + " " + merges[r].second, static_cast<std::int64_t>(r));
  }
  auto special = [&](const char* name) {
    auto it = vocab_.find(name);
    if (it == vocab_.end())
      throw UserError(what_ + ": vocabulary lacks the special token " + std::string(name));
    return it->second;
  };
  bos_id_ = special("<|startoftext|>");
  eos_id_ = special("<|endoftext|>");
  pad_id_ = eos_id_;
  for (int b = 0; b < 256; ++b) {
    std::string sym;
    append_utf8(sym, byte_encoder()[b]);
    if (!vocab_.count(sym))
      throw UserError(what_ + ": vocabulary lacks the byte symbol for byte " + std::to_string(b));
  }
}

ClipTokenizer ClipTokenizer::from_vocab_merges(const std::filesystem::path& vocab_json,
                                               const std::filesystem::path& merges_txt) {
  const nlohmann::json j = read_json_file(vocab_json);
  if (!j.is_object()) throw UserError(vocab_json.string() + ": not a JSON object");
  std::unordered_map<std::string, std::int64_t> vocab;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it.value().is_number_integer())
      throw UserError(vocab_json.string() + ": id of '" + it.key() + "' is not an integer");
    vocab.emplace(it.key(), it.value().get<std::int64_t>());
  }
  return ClipTokenizer(std::move(vocab), parse_merge_lines(read_text_file(merges_txt), merges_txt.string()),
                       vocab_json.parent_path().string());
}

ClipTokenizer ClipTokenizer::from_tokenizer_json(const std::filesystem::path& path) {
  const std::string what = path.string();
  const nlohmann::json j = read_json_file(path);
  if (!j.is_object()) throw UserError(what + ": not a JSON object");
  auto model = j.find("model");
  if (model == j.end() || !model->is_object()) throw UserError(what + ": no 'model' object");
  auto v = model->find("vocab");
  auto m = model->find("merges");
  if (v == model->end() || !v->is_object() || m == model->end() || !m->is_array()) {
    throw UserError(what + ": model needs 'vocab' (object) and 'merges' (array)");
  }
  std::unordered_map<std::string, std::int64_t> vocab;
  for (auto it = v->begin(); it != v->end(); ++it) {
    if (!it.value().is_number_integer())
      throw UserError(what + ": id of '" + it.key() + "' is not an integer");
    vocab.emplace(it.key(), it.value().get<std::int64_t>());
  }
  if (auto added = j.find("added_tokens"); added != j.end() && added->is_array()) {
    for (const auto& t : *added) {
      if (t.is_object() && t.contains("content") && t.contains("id") && t["content"].is_string() &&
          t["id"].is_number_integer()) {
        vocab.emplace(t["content"].get<std::string>(), t["id"].get<std::int64_t>());
      }
    }
  }
  std::vector<std::pair<std::string, std::string>> merges;
  for (const auto& e : *m) {
    if (e.is_string()) {
      const auto s = e.get<std::string>();
      const auto sp = s.find(' ');
      if (sp == std::string::npos) throw UserError(what + ": merge '" + s + "' has no space");
      merges.emplace_back(s.substr(0, sp), s.substr(sp + 1));
    } else if (e.is_array() && e.size() == 2 && e[0].is_string() && e[1].is_string()) {
      merges.emplace_back(e[0].get<std::string>(), e[1].get<std::string>());
    } else {
      throw UserError(what + ": bad merge entry " + e.dump());
    }
  }
  return ClipTokenizer(std::move(vocab), std::move(merges), what);
}

ClipTokenizer ClipTokenizer::from_bpe_gz(const std::filesystem::path& path) {
  auto merges = parse_merge_lines(read_gz(path), path.string());
  std::unordered_map<std::string, std::int64_t> vocab;
  std::int64_t next = 0;
  auto add = [&](const std::string& tok) { vocab.emplace(tok, next++); };
  // Symbol order of bytes_to_unicode(): the printable bytes first, then the remapped ones.
  std::vector<std::string> symbols;
  for (int pass = 0; pass < 2; ++pass) {
    for (int b = 0; b < 256; ++b) {
      const bool printable = byte_encoder()[b] == static_cast<char32_t>(b);
      if (printable != (pass == 0)) continue;
      std::string s;
      append_utf8(s, byte_encoder()[b]);
      symbols.push_back(s);
    }
  }
  for (const auto& s : symbols) add(s);
  for (const auto& s : symbols) add(s + "</w>");
  for (const auto& [a, b] : merges) add(a + b);
  add("<|startoftext|>");
  add("<|endoftext|>");
  return ClipTokenizer(std::move(vocab), std::move(merges), path.string());
}

ClipTokenizer ClipTokenizer::from_directory(const std::filesystem::path& dir) {
  if (std::filesystem::is_regular_file(dir / "vocab.json") &&
      std::filesystem::is_regular_file(dir / "merges.txt")) {
    return from_vocab_merges(dir / "vocab.json", dir / "merges.txt");
  }
  if (std::filesystem::is_regular_file(dir / "tokenizer.json"))
    return from_tokenizer_json(dir / "tokenizer.json");
  if (std::filesystem::is_regular_file(dir / "bpe_simple_vocab_16e6.txt.gz")) {
    return from_bpe_gz(dir / "bpe_simple_vocab_16e6.txt.gz");
  }
  throw UserError(dir.string() +
                  ": no tokenizer files (vocab.json + merges.txt, tokenizer.json, or "
                  "bpe_simple_vocab_16e6.txt.gz)");
}

std::vector<std::string> ClipTokenizer::bpe(const std::string& token) const {
  std::u32string cps;
  decode_utf8(token, cps, true);
  std::vector<std::string> word;
  for (char32_t cp : cps) {
    std::string s;
    append_utf8(s, cp);
    word.push_back(std::move(s));
  }
  if (word.empty()) return word;
  word.back() += "</w>";
  while (word.size() > 1) {
    std::int64_t best = INT64_MAX;
    std::size_t best_i = 0;
    for (std::size_t i = 0; i + 1 < word.size(); ++i) {
      auto it = ranks_.find(word[i] + " " + word[i + 1]);
      if (it != ranks_.end() && it->second < best) {
        best = it->second;
        best_i = i;
      }
    }
    if (best == INT64_MAX) break;
    const std::string first = word[best_i], second = word[best_i + 1];
    std::vector<std::string> merged;
    merged.reserve(word.size());
    for (std::size_t i = 0; i < word.size();) {
      if (i + 1 < word.size() && word[i] == first && word[i + 1] == second) {
        merged.push_back(first + second);
        i += 2;
      } else {
        merged.push_back(word[i]);
        ++i;
      }
    }
    word = std::move(merged);
  }
  return word;
}

std::vector<std::int64_t> ClipTokenizer::encode(std::string_view text) const {
  std::vector<std::int64_t> ids;
  for (const auto& pre : clip_pretokenize(clip_clean_text(text))) {
    if (pre == "<|startoftext|>" || pre == "<|endoftext|>") {
      ids.push_back(pre == "<|startoftext|>" ? bos_id_ : eos_id_);
      continue;
    }
    std::string mapped;
    for (unsigned char b : pre) append_utf8(mapped, byte_encoder()[b]);
    for (const auto& sym : bpe(mapped)) {
      auto it = vocab_.find(sym);
      if (it == vocab_.end()) throw UserError(what_ + ": BPE symbol '" + sym + "' is not in the vocabulary");
      ids.push_back(it->second);
    }
  }
  return ids;
}

std::vector<std::int64_t> ClipTokenizer::tokenize(std::string_view text, std::int64_t context_length,
                                                  bool pad, std::vector<std::int64_t>* attention_mask) const {
  if (context_length < 2)
    throw UserError("tokenizer: context_length must be >= 2, got " + std::to_string(context_length));
  auto body = encode(text);
  if (static_cast<std::int64_t>(body.size()) > context_length - 2)
    body.resize(static_cast<std::size_t>(context_length - 2));
  std::vector<std::int64_t> ids;
  ids.reserve(static_cast<std::size_t>(context_length));
  ids.push_back(bos_id_);
  ids.insert(ids.end(), body.begin(), body.end());
  ids.push_back(eos_id_);
  const std::size_t real = ids.size();
  if (pad) ids.resize(static_cast<std::size_t>(context_length), pad_id_);
  if (attention_mask) {
    attention_mask->assign(ids.size(), 0);
    std::fill(attention_mask->begin(), attention_mask->begin() + static_cast<std::ptrdiff_t>(real), 1);
  }
  return ids;
}

std::string ClipTokenizer::decode(const std::vector<std::int64_t>& ids) const {
  std::string joined;
  for (auto id : ids) {
    if (id == bos_id_ || id == eos_id_ || id < 0 || id >= static_cast<std::int64_t>(id_to_token_.size()))
      continue;
    joined += id_to_token_[static_cast<std::size_t>(id)];
  }
  std::array<int, 0x200> decoder{};
  decoder.fill(-1);
  for (int b = 0; b < 256; ++b) decoder[byte_encoder()[b]] = b;
  std::string bytes;
  std::u32string cps;
  for (std::size_t pos = 0; pos < joined.size();) {
    if (joined.compare(pos, 4, "</w>") == 0) {
      bytes.push_back(' ');
      pos += 4;
      continue;
    }
    std::size_t len = 1;
    const auto c = static_cast<unsigned char>(joined[pos]);
    if (c >= 0xF0)
      len = 4;
    else if (c >= 0xE0)
      len = 3;
    else if (c >= 0xC0)
      len = 2;
    decode_utf8(joined.substr(pos, len), cps, true);
    if (!cps.empty() && cps[0] < decoder.size() && decoder[cps[0]] >= 0)
      bytes.push_back(static_cast<char>(decoder[cps[0]]));
    pos += len;
  }
  decode_utf8(bytes, cps, true);
  auto text = to_utf8(cps);
  const auto b = text.find_first_not_of(' ');
  const auto e = text.find_last_not_of(' ');
  return b == std::string::npos ? std::string() : text.substr(b, e - b + 1);
}

}  // namespace gp::model
