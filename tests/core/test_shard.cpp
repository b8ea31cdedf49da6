#include <gtest/gtest.h>

#include <vector>

#include "core/error.h"
#include "core/shard.h"

namespace {

TEST(Shard, ParsesAndRejectsWithTheValue) {
  const gp::Shard s = gp::Shard::parse("2/5");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 5);
  EXPECT_EQ(s.to_string(), "2/5");
  for (const char* bad :
       {"", "3", "1/", "/2", "a/2", "2/2", "5/3", "0/0", "-1/2", "1/2/3", "1 /2", "9999999999/1"}) {
    try {
      gp::Shard::parse(bad, "--shard");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const gp::UserError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("--shard '") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
}

TEST(Shard, RangesAreContiguousDisjointAndCoverEveryItem) {
  for (std::int64_t items : {0, 1, 2, 7, 10, 13}) {
    for (std::int64_t n = 1; n <= 6; ++n) {
      std::vector<int> owner(static_cast<std::size_t>(items), -1);
      std::int64_t next = 0;
      for (std::int64_t i = 0; i < n; ++i) {
        const gp::Shard s{i, n};
        EXPECT_EQ(s.begin(items), next) << items << " items, shard " << s.to_string();
        const std::int64_t size = s.end(items) - s.begin(items);
        EXPECT_GE(size, items / n);
        EXPECT_LE(size, items / n + 1);
        for (std::int64_t k = s.begin(items); k < s.end(items); ++k) {
          EXPECT_EQ(owner[static_cast<std::size_t>(k)], -1);
          owner[static_cast<std::size_t>(k)] = static_cast<int>(i);
          EXPECT_TRUE(s.contains(k, items));
        }
        next = s.end(items);
      }
      EXPECT_EQ(next, items);
    }
  }
  EXPECT_TRUE(gp::Shard{}.whole());
  EXPECT_EQ(gp::Shard{}.end(9), 9);
}

}  // namespace
