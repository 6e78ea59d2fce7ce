// The programs' shared reading of option values (docs/file-formats.md section 1): the
// whole text is the value, in its range, and an error names the flag, the text and
// what the flag takes.
#include "sampler/core/cli.h"

#include <gtest/gtest.h>

#include <string>

namespace pixent::cli {
namespace {

TEST(CliParse, PositiveIntegers) {
    EXPECT_EQ(*parse_positive_int("--width", "1"), 1);
    EXPECT_EQ(*parse_positive_int("--width", "640"), 640);
    EXPECT_EQ(*parse_positive_int("--width", "2147483647"), 2147483647);
    for (const char* bad : {"", "0", "-5", "abc", "64x", "2.5", " 8", "8 ", "+8", "1e3",
                            "0x10", "2147483648", "99999999999999999999"}) {
        SCOPED_TRACE(bad);
        const auto r = parse_positive_int("--width", bad);
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error(),
                  "--width: '" + std::string(bad) + "' is not a positive integer");
    }
}

TEST(CliParse, NonNegativeAndBoundedIntegers) {
    EXPECT_EQ(*parse_non_negative_int("--seed", "0"), 0);
    EXPECT_EQ(*parse_non_negative_int("--seed", "17"), 17);
    EXPECT_EQ(parse_non_negative_int("--seed", "-1").error(),
              "--seed: '-1' is not a non-negative integer");
    EXPECT_EQ(*parse_int("--passes", "2", 2), 2);
    EXPECT_EQ(parse_int("--passes", "1", 2).error(),
              "--passes: '1' is not an integer >= 2");
    EXPECT_EQ(*parse_int("--n", "4", 1, 4), 4);
    EXPECT_EQ(parse_int("--n", "5", 1, 4).error(),
              "--n: '5' is not an integer in [1, 4]");
}

TEST(CliParse, Numbers) {
    EXPECT_EQ(*parse_number("--budget", "24", 0), 24.0);
    EXPECT_EQ(*parse_number("--budget", "0", 0), 0.0);
    EXPECT_EQ(*parse_number("--budget", "2.5", 0), 2.5);
    EXPECT_EQ(*parse_number("--budget", "1e2", 0), 100.0);
    EXPECT_EQ(*parse_number("--delta", "1", 0, 1), 1.0);
    EXPECT_EQ(*parse_number("--delta", ".25", 0, 1), 0.25);
    for (const char* bad : {"", "-1", "lots", "3x", "inf", "nan", "1e400", " 1"}) {
        SCOPED_TRACE(bad);
        const auto r = parse_number("--budget", bad, 0);
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error(),
                  "--budget: '" + std::string(bad) + "' is not a non-negative number");
    }
    EXPECT_EQ(parse_number("--delta", "1.5", 0, 1).error(),
              "--delta: '1.5' is not a number in [0, 1]");
    EXPECT_EQ(parse_number("--x", "0.5", 1).error(), "--x: '0.5' is not a number >= 1");
}

TEST(CliParse, PositiveNumbers) {
    EXPECT_EQ(*parse_positive_number("--target-error", "0.05"), 0.05);
    for (const char* bad : {"0", "-1", "", "x", "inf"}) {
        SCOPED_TRACE(bad);
        EXPECT_EQ(parse_positive_number("--target-error", bad).error(),
                  "--target-error: '" + std::string(bad) + "' is not a positive number");
    }
}

TEST(CliParse, Sizes) {
    EXPECT_EQ(*parse_size("--max-memory", "4096"), 4096u);
    EXPECT_EQ(*parse_size("--max-memory", "2K"), 2048u);
    EXPECT_EQ(*parse_size("--max-memory", "1G"), uint64_t(1) << 30);
    EXPECT_EQ(parse_size("--max-memory", "3Q").error(),
              "--max-memory: '3Q' is not a size such as 4096, 512K, 64M or 2G");
    EXPECT_FALSE(parse_size("--max-memory", ""));
    EXPECT_FALSE(parse_size("--max-memory", "-1K"));
    // 0 is no limit of any use, and was taken as none.
    for (const char* zero : {"0", "0K", "0.1"}) {
        SCOPED_TRACE(zero);
        EXPECT_EQ(parse_size("--max-memory", zero).error(),
                  "--max-memory: '" + std::string(zero) +
                      "' is not a size above 0 (the default is half of physical memory)");
    }
}

TEST(CliParse, ReadOptionLeavesTheDefaultWhenNotGiven) {
    int value = 8;
    EXPECT_TRUE(read_option("--spp", OptionText{}, parse_positive_int, value));
    EXPECT_EQ(value, 8);
    EXPECT_TRUE(read_option("--spp", OptionText{"32"}, parse_positive_int, value));
    EXPECT_EQ(value, 32);
    const Status bad = read_option("--spp", OptionText{"0"}, parse_positive_int, value);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error(), "--spp: '0' is not a positive integer");
    EXPECT_EQ(value, 32);
    // Given but empty is a value, and a wrong one.
    EXPECT_FALSE(read_option("--spp", OptionText{""}, parse_positive_int, value));
}

// The command line through CLI11 as a program declares it.
struct Parsed {
    std::optional<int> done;
    OptionText width;
    std::string output;
    CommonOptions common;
};

Parsed parse(std::vector<const char*> args) {
    Parsed p;
    CLI::App app;
    describe(app, "pixent-test [options]", "Tests the command line.");
    text_option(app, "--width", "W", p.width)->description("Image width");
    app.add_option("-o", p.output, "Output")->type_name("FILE");
    add_common_options(app, p.common);
    args.insert(args.begin(), "pixent-test");
    p.done = parse_command_line(app, int(args.size()), args.data(), "pixent-test", "1",
                                p.common);
    return p;
}

TEST(CliParse, EqualsSignsSplitLongOptions) {
    const Parsed p = parse({"--width=64", "-o", "a=b.exr", "--threads=3"});
    EXPECT_FALSE(p.done);
    EXPECT_EQ(p.width, OptionText{"64"});
    EXPECT_EQ(p.output, "a=b.exr");
    EXPECT_EQ(p.common.threads, 3);
    const Parsed same = parse({"--width", "64", "--threads", "3"});
    EXPECT_EQ(same.width, p.width);
    EXPECT_EQ(same.common.threads, 3);
    // A value may itself hold '='; "--width=" is a width of nothing.
    EXPECT_EQ(parse({"--width=a=b"}).width, OptionText{"a=b"});
    EXPECT_EQ(parse({"--width="}).done, 2);
}

TEST(CliParse, ThreadsAreCheckedAndHelpHasAShortForm) {
    EXPECT_EQ(parse({"--threads", "-2"}).done, 2);
    EXPECT_EQ(parse({"--threads", "two"}).done, 2);
    EXPECT_EQ(parse({"--threads", "0"}).common.threads, 0);
    EXPECT_EQ(parse({"--frobnicate"}).done, 2);
    EXPECT_EQ(parse({"--width"}).done, 2);
    EXPECT_EQ(parse({"loose"}).done, 2);
    EXPECT_TRUE(parse({"-h"}).common.help);
    EXPECT_TRUE(parse({"--help"}).common.help);
}

// A repeated option keeps its last value, and a value may start with '-'.
TEST(CliParse, TheLastValueOfARepeatedOptionIsKept) {
    const Parsed p = parse({"--width", "8", "--width", "16", "-o", "-x.exr"});
    EXPECT_FALSE(p.done);
    EXPECT_EQ(p.width, OptionText{"16"});
    EXPECT_EQ(p.output, "-x.exr");
    EXPECT_EQ(parse({"--width", "-5"}).width, OptionText{"-5"});
}

// --help: the usage, the description, then each option's names and its help wrapped
// beside them, continued two columns in.
TEST(CliParse, HelpIsWrappedToTheWidth) {
    CLI::App app;
    OptionText width;
    CommonOptions common;
    describe(app, "pixent-test [options]", "Tests the command line.", "\nThe end.");
    text_option(app, "--width", "W", width)
        ->description("Image width, in pixels, of the image that is written");
    section(app, "More:");
    add_common_options(app, common);
    EXPECT_EQ(help_text(app, 40), "Usage: pixent-test [options]\n"
                                  "\n"
                                  "Tests the command line.\n"
                                  "\n"
                                  "    --width W    Image width, in pixels,\n"
                                  "                   of the image that is\n"
                                  "                   written\n"
                                  "More:\n"
                                  "    --threads N  Threads (0: all cores)\n"
                                  "    --quiet      No progress bar, no\n"
                                  "                   summary\n"
                                  "    --help       Print this help and\n"
                                  "                   exit (also -h)\n"
                                  "    --version    Print the version and\n"
                                  "                   exit\n"
                                  "\n"
                                  "The end.\n");
}

} // namespace
} // namespace pixent::cli
