#pragma once
// Shared helpers of the fuzz targets (fuzz/README.md). Each target defines
// LLVMFuzzerTestOneInput; bad input must end in gp::UserError (the project's "clear error"),
// which the targets catch; any other exception, a crash or a sanitizer report is a finding.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace gp::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Splits an input into files at lines "====" (multi-file formats: a dataset's meta files, a
// raw recording's JSON and JSONL).
inline std::vector<std::string> split_parts(std::string_view text) {
  std::vector<std::string> parts;
  const std::string_view sep = "\n====\n";
  std::size_t start = 0;
  for (;;) {
    const std::size_t at = text.find(sep, start);
    if (at == std::string_view::npos) {
      parts.emplace_back(text.substr(start));
      return parts;
    }
    parts.emplace_back(text.substr(start, at - start));
    start = at + sep.size();
  }
}

// A scratch directory for this process, emptied on each call.
inline std::filesystem::path scratch_dir(const char* name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("gp_fuzz_" + std::string(name) + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void write_file(const std::filesystem::path& path, std::string_view bytes) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace gp::fuzz
