// core/files.h and core/json_file.h: atomic writes, the temporary-name rule, stale temporaries,
// and reads whose errors name the file.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"

namespace gp {
namespace {
namespace fs = std::filesystem;

struct TempDir {
  fs::path path =
      fs::temp_directory_path() / ("gp_files_test_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

int entries(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().empty() ? 0 : 1;
  return n;
}

void expect_error_naming(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one naming " << needle;
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Files, TempNamesAreUniqueBesideTheTarget) {
  const fs::path target = "/some/dir/out.json";
  const fs::path a = temp_path_for(target), b = temp_path_for(target);
  EXPECT_NE(a, b);
  EXPECT_EQ(a.parent_path(), target.parent_path());
  const std::string prefix = ".out.json.tmp-" + std::to_string(::getpid()) + "-";
  EXPECT_EQ(a.filename().string().rfind(prefix, 0), 0u) << a;
}

TEST(Files, WritesReplaceWholeAndReadBack) {
  TempDir d;
  const fs::path p = d.path / "x.txt";
  write_text_atomic(p, "first");
  write_text_atomic(p, "second, longer");
  EXPECT_EQ(read_text_file(p), "second, longer");
  const std::vector<std::uint8_t> bytes = {0, 1, 2, 255};
  write_file_atomic(p, bytes);
  EXPECT_EQ(read_file_bytes(p), bytes);
  EXPECT_EQ(entries(d.path), 1);
}

TEST(Files, AFailedWriteLeavesTheTargetAndNoTemporary) {
  TempDir d;
  const fs::path p = d.path / "keep.txt";
  write_text_atomic(p, "old");
  EXPECT_THROW(write_atomic(p,
                            [](const fs::path& tmp) {
                              std::ofstream(tmp) << "half";
                              throw std::runtime_error("writer died");
                            }),
               std::runtime_error);
  EXPECT_EQ(read_text_file(p), "old");
  EXPECT_EQ(entries(d.path), 1);
  // A directory written in the temporary, committed whole.
  write_atomic(d.path / "dir", [](const fs::path& tmp) {
    fs::create_directories(tmp / "a");
    std::ofstream(tmp / "a" / "f") << "x";
  });
  EXPECT_EQ(read_text_file(d.path / "dir" / "a" / "f"), "x");
  expect_error_naming([&] { write_text_atomic(d.path / "no" / "such" / "f.txt", "x"); }, "f.txt");
}

TEST(Files, StaleTemporariesOfDeadProcessesAreRemoved) {
  TempDir d;
  const fs::path target = d.path / "out";
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  ::waitpid(child, &status, 0);  // a pid that no longer runs
  const fs::path dead = d.path / (".out.tmp-" + std::to_string(child) + "-0");
  const fs::path live = temp_path_for(target);  // this process's own
  const fs::path other = d.path / ".outer.tmp-1-0";
  fs::create_directories(dead / "sub");
  fs::create_directories(live);
  fs::create_directories(other);
  std::vector<std::string> lines;
  EXPECT_EQ(remove_stale_temps(target, [&](const std::string& s) { lines.push_back(s); }), 1);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].find(dead.filename().string()), std::string::npos);
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));  // another target's
}

TEST(JsonFile, ReadsWritesAndNamesTheFileInErrors) {
  TempDir d;
  const fs::path p = d.path / "a.json";
  write_json_atomic(p, nlohmann::json{{"k", 1}, {"s", "v"}});
  EXPECT_EQ(read_json_file(p).at("k"), 1);
  nlohmann::ordered_json o;
  o["z"] = 1;
  o["a"] = 2;
  write_json_atomic(p, o, 4);
  EXPECT_EQ(read_json_file<nlohmann::ordered_json>(p).begin().key(), "z");
  write_text_atomic(p, "{not json");
  expect_error_naming([&] { read_json_file(p); }, "a.json: malformed JSON");
  expect_error_naming([&] { read_json_file(d.path / "missing.json"); }, "missing.json: file not found");
  const fs::path l = d.path / "b.jsonl";
  write_text_atomic(l, "{\"a\": 1}\n\n{\"a\": 2}\n[3]\n");
  expect_error_naming([&] { read_jsonl_file(l); }, "b.jsonl:4: expected a JSON object");
  write_text_atomic(l, "{\"a\": 1}\n\n{\"a\": 2}\n");
  EXPECT_EQ(read_jsonl_file(l).size(), 2u);
  const nlohmann::json j = {{"n", 2.5}, {"i", 3}, {"s", "x"}};
  EXPECT_EQ(json_number(j, "n", "src"), 2.5);
  EXPECT_EQ(json_integer(j, "i", "src"), 3);
  expect_error_naming([&] { json_integer(j, "n", "src"); }, "src: field 'n' must be an integer");
  expect_error_naming([&] { json_field(j, "q", "src"); }, "src: field 'q' is missing");
}

}  // namespace
}  // namespace gp
