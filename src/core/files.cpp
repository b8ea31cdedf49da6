#include "core/files.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/error.h"

namespace gp {

namespace fs = std::filesystem;

fs::path temp_path_for(const fs::path& target) {
  static std::atomic<unsigned long> counter{0};
  // Appended piecewise: `"." + string + ...` trips GCC 12's false -Wrestrict (bug 105329).
  std::string name = ".";
  name += target.filename().string();
  name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
  return target.parent_path() / name;
}

std::int64_t remove_stale_temps(const fs::path& target, const std::function<void(const std::string&)>& log) {
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string prefix = ".";
  prefix += target.filename().string();
  prefix += ".tmp-";
  std::int64_t removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    const auto dash = rest.find('-');
    if (dash == 0 || dash == std::string::npos || rest.find_first_not_of("0123456789") != dash) continue;
    const long pid = std::stol(rest.substr(0, dash));
    if (pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
    if (log) log("removed the temporary of an interrupted run: " + it->path().string());
    ++removed;
  }
  return removed;
}

void commit_temp(const fs::path& tmp, const fs::path& target) {
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    const std::string why = ec.message();
    fs::remove_all(tmp, ec);
    throw UserError(target.string() + ": cannot move the written file into place: " + why);
  }
}

void write_atomic(const fs::path& target, const std::function<void(const fs::path& tmp)>& write) {
  const fs::path tmp = temp_path_for(target);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  commit_temp(tmp, target);
}

void write_file_atomic(const fs::path& target, std::span<const std::uint8_t> bytes) {
  write_atomic(target, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw UserError(target.string() + ": cannot create " + tmp.filename().string());
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw UserError(target.string() + ": write failed");
  });
}

void write_text_atomic(const fs::path& target, std::string_view text) {
  write_file_atomic(target, {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
}

std::vector<std::uint8_t> read_file_bytes(const fs::path& path) {
  const std::string text = read_text_file(path);
  return {text.begin(), text.end()};
}

std::string read_text_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw UserError(path.string() + ": file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(path.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw UserError(path.string() + ": read failed");
  return s.str();
}

}  // namespace gp
