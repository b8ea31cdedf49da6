// The suite's skip rules, checked on a probe binary and on the configured build itself:
// - a skipped case makes the binary print the marker CTest reports as "skipped" (and a failing
//   case suppresses it, since a skip match would hide the failure);
// - under CI=true a missing prerequisite is a failure;
// - every GoogleTest binary registered in this build carries the skip rule;
// - under CI=true, configuring a pytest without the Python environment is an error.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

namespace {
namespace fs = std::filesystem;

struct Result {
  int status = -1;
  std::string output;
};

Result run(const std::string& command) {
  Result r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int w = ::pclose(p);
  r.status = WIFEXITED(w) ? WEXITSTATUS(w) : 128;
  return r;
}

bool skip_rule_matches(const std::string& output) {
  return std::regex_search(output, std::regex(GP_SKIP_REGEX));
}

TEST(Prerequisite, MissingOneIsASkipOutsideCi) {
  const Result r = run("env -u CI -u GP_PROBE_FAIL " GP_PROBE);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("[  SKIPPED ] Probe.MissingPrerequisite"), std::string::npos) << r.output;
  EXPECT_TRUE(skip_rule_matches(r.output)) << r.output;
  // CI set to anything but "true" is not CI.
  const Result other = run("env -u GP_PROBE_FAIL CI=1 " GP_PROBE);
  EXPECT_EQ(other.status, 0) << other.output;
  EXPECT_TRUE(skip_rule_matches(other.output)) << other.output;
}

TEST(Prerequisite, MissingOneFailsUnderCi) {
  const Result r = run("env -u GP_PROBE_FAIL CI=true " GP_PROBE);
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("missing prerequisite under CI=true"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("[  FAILED  ] Probe.MissingPrerequisite"), std::string::npos) << r.output;
  EXPECT_FALSE(skip_rule_matches(r.output)) << r.output;
}

TEST(Prerequisite, AFailureIsNeverReportedAsASkip) {
  const Result r = run("env -u CI GP_PROBE_FAIL=1 " GP_PROBE);
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("[  SKIPPED ] Probe.MissingPrerequisite"), std::string::npos) << r.output;
  EXPECT_FALSE(skip_rule_matches(r.output)) << r.output;
}

// Every registered test whose command is a binary of this build (not Python) has the skip rule.
TEST(Prerequisite, EveryGoogleTestBinaryCarriesTheSkipRule) {
  const Result r = run("\"" GP_CTEST "\" --show-only=json-v1 --test-dir \"" GP_BUILD_DIR "\"");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  const std::string bin_dir = (fs::path(GP_BUILD_DIR) / "bin").string();
  int gtests = 0;
  for (const auto& t : j.at("tests")) {
    if (!t.contains("command") || t["command"].empty()) continue;
    const std::string exe = t["command"][0].get<std::string>();
    if (exe.rfind(bin_dir, 0) != 0) continue;
    ++gtests;
    std::string skip;
    for (const auto& p : t.value("properties", nlohmann::json::array())) {
      if (p.value("name", "") == "SKIP_REGULAR_EXPRESSION") skip = p["value"].dump();
    }
    EXPECT_NE(skip.find("gazeprompt-gtest"), std::string::npos)
        << t.value("name", "?") << " has no skip rule";
  }
  EXPECT_GT(gtests, 10);
}

TEST(Prerequisite, UnregistrablePytestIsAConfigureErrorUnderCi) {
  const fs::path dir = fs::temp_directory_path() / ("gp_ci_configure_" + std::to_string(::getpid()));
  const std::string configure = "\"" GP_CMAKE "\" -S \"" GP_SOURCE_DIR
                                "/tests/support/ci_configure\" -DGP_REPO=\"" GP_SOURCE_DIR "\" -B \"" +
                                dir.string();
  const Result ci = run("env CI=true " + configure + "/ci\"");
  EXPECT_NE(ci.status, 0) << ci.output;
  EXPECT_NE(ci.output.find("CI=true but no GP_VENV"), std::string::npos) << ci.output;  // CMake wraps lines
  EXPECT_NE(ci.output.find("probe_pytest"), std::string::npos) << ci.output;
  const Result local = run("env -u CI " + configure + "/local\"");
  EXPECT_EQ(local.status, 0) << local.output;
  EXPECT_NE(local.output.find("no GP_VENV: skipping probe_pytest"), std::string::npos) << local.output;
  fs::remove_all(dir);
}

}  // namespace
