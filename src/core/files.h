#pragma once
// Files written so that no reader ever sees a half-written one, and read with errors that name
// them. The one temporary-name rule of the project: temp_path_for(target) is the hidden
// ".<name>.tmp-<pid>-<n>" in the target's own directory (so the final rename is atomic on POSIX),
// unique per process and call. A writer fills the temporary and renames it over the
// target only once complete; on any failure the temporary is removed and the target is left as
// it was.
//
// Errors: gp::UserError naming the target (or the file read). Thread-safe: calls on different
// targets may run concurrently; two concurrent writers of one target leave one of the two whole.
// The C++ standard library only.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gp {

std::filesystem::path temp_path_for(const std::filesystem::path& target);

// Removes the temporaries of `target` left by processes that no longer run (a killed writer);
// those of live processes are kept. Writers of large outputs (datasets, run folders) call it
// before they start. Returns how many were removed; `log` (may be empty) gets one line each.
std::int64_t remove_stale_temps(const std::filesystem::path& target,
                                const std::function<void(const std::string&)>& log = {});

// Renames `tmp` (a file, or a directory when `target` does not exist) onto `target`; on failure
// removes `tmp` and throws.
void commit_temp(const std::filesystem::path& tmp, const std::filesystem::path& target);

// write(tmp) creates the file (or directory) at a fresh temporary path; it is then committed.
// Whatever write throws propagates after the temporary is removed.
void write_atomic(const std::filesystem::path& target,
                  const std::function<void(const std::filesystem::path& tmp)>& write);

void write_file_atomic(const std::filesystem::path& target, std::span<const std::uint8_t> bytes);
void write_text_atomic(const std::filesystem::path& target, std::string_view text);

std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path);
std::string read_text_file(const std::filesystem::path& path);

}  // namespace gp
