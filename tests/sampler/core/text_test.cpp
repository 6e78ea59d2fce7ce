// The shared text helpers: option values trimmed and split, byte counts in messages.
#include "sampler/core/text.h"

#include <gtest/gtest.h>

namespace pixent {
namespace {

TEST(Text, TrimLeavesTheTextBetweenTheSpaces) {
    EXPECT_EQ(trim("  a b \t\n"), "a b");
    EXPECT_EQ(trim("CB"), "CB");
    EXPECT_EQ(trim(" \t "), "");
    EXPECT_EQ(trim(""), "");
}

TEST(Text, SplitKeepsEmptyFieldsAndAnEmptyTextHasNone) {
    using Fields = std::vector<std::string_view>;
    EXPECT_EQ(split("a,,b,", ','), (Fields{"a", "", "b", ""}));
    EXPECT_EQ(split("0.4,0.3,0.6", ','), (Fields{"0.4", "0.3", "0.6"}));
    EXPECT_EQ(split("sigma3", '+'), (Fields{"sigma3"}));
    EXPECT_TRUE(split("", ',').empty());
}

TEST(Text, JoinPutsTheSeparatorBetween) {
    EXPECT_EQ(join({"C", "CB", "Cg"}, ", "), "C, CB, Cg");
    EXPECT_EQ(join({"C"}, ","), "C");
    EXPECT_EQ(join({}, ","), "");
}

TEST(Text, MemoryTextInBinaryUnits) {
    EXPECT_EQ(memory_text(0), "0 B");
    EXPECT_EQ(memory_text(1023), "1023 B");
    EXPECT_EQ(memory_text(15300), "14 KB");
    EXPECT_EQ(memory_text(1 << 20), "1.0 MB");
    EXPECT_EQ(memory_text(15300000), "14.6 MB");
    EXPECT_EQ(memory_text(uint64_t(1) << 30), "1.0 GB");
    EXPECT_EQ(memory_text(960000000000), "894.1 GB");
}

} // namespace
} // namespace pixent
