// Progress and results as a user sees them in a terminal (script(1) gives the programs
// one): a bar for every long step, driven by the work done, and the files written.

#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using pixent::test::quote;
using pixent::test::run_shell;

namespace {

bool have_script() {
    return run_shell("command -v script >/dev/null").status == 0;
}

// Runs `command` in `dir` with a terminal for its stdout and stderr, which it returns.
pixent::test::RunResult in_terminal(const fs::path& dir, const std::string& command) {
    return run_shell(dir, "script -qec " + quote(command) + " /dev/null");
}

// The percentages the bar labelled `label` drew, in order.
std::vector<int> bar_percents(const std::string& out, const std::string& label) {
    std::vector<int> percents;
    const std::string start = label + " [";
    for (size_t at = out.find(start); at != std::string::npos;
         at = out.find(start, at + 1)) {
        const size_t end = out.find("] ", at);
        if (end != std::string::npos)
            percents.push_back(std::atoi(out.c_str() + end + 2));
    }
    return percents;
}

// A bar that is drawn below 100% first and ends at 100%.
void expect_bar_grows(const std::string& out, const std::string& label) {
    SCOPED_TRACE(label);
    const std::vector<int> percents = bar_percents(out, label);
    ASSERT_FALSE(percents.empty()) << out;
    EXPECT_LT(percents.front(), 100) << out;
    EXPECT_EQ(percents.back(), 100) << out;
}

} // namespace

// The resumed pass's bar grows as its rays are traced, though the whole image is one
// block of the resumed file; the program lists the files it wrote.
TEST(Progress, ResumedPassShowsItsRaysInATerminal) {
    if (!have_script())
        GTEST_SKIP() << "no script(1) to give the program a terminal";
    const fs::path dir = pixent::test::scratch_dir();
    ASSERT_EQ(run_shell(dir, quote(PIXENT_TRACE) +
                                 " -o p1.exr --deep p1.deep.exr "
                                 "--spp 2 --width 64 --height 48 --quiet")
                  .status,
              0);
    ASSERT_EQ(run_shell(dir, quote(PIXENT_SAMPLE) +
                                 " p1.deep.exr -o spp.exr --budget 6 --quiet")
                  .status,
              0);
    const auto r = in_terminal(
        dir, quote(PIXENT_TRACE) + " --spp-map spp.exr --resume p1.deep.exr -o f.exr "
                                   "--deep f.deep.exr --threads 2");
    ASSERT_EQ(r.status, 0) << r.out;
    expect_bar_grows(r.out, "pixent-trace");
    EXPECT_NE(r.out.find("\nwrote f.deep.exr\r\nwrote f.exr\r\n"), std::string::npos)
        << r.out;
}

// pixent-render draws a bar for each pass and each measuring, and lists the run's files.
// The measuring counts the deep file's chunks of 65536 pixels: the image is two.
TEST(Progress, RenderShowsEveryStepAndListsItsFiles) {
    if (!have_script())
        GTEST_SKIP() << "no script(1) to give the program a terminal";
    const fs::path dir = pixent::test::scratch_dir();
    const auto r = in_terminal(dir, quote(PIXENT_RENDER) +
                                        " -o out --width 128 --height 1024 --spp 1 "
                                        "--budget 2 --passes 3 --threads 2");
    ASSERT_EQ(r.status, 0) << r.out;
    for (const char* step : {"pass 1", "maps 1", "pass 2", "maps 2", "pass 3"})
        expect_bar_grows(r.out, step);
    for (const char* file :
         {"out/final.exr", "out/maps.exr", "out/summary.txt", "out/png/final.png"})
        EXPECT_NE(r.out.find(std::string("\nwrote ") + file + "\r\n"), std::string::npos)
            << file << "\n"
            << r.out;
}

// Off a terminal the summaries and the lists go to stdout, nothing to stderr.
TEST(Progress, SummariesAndFilesGoToStdout) {
    const fs::path dir = pixent::test::scratch_dir();
    const auto t = run_shell(dir, quote(PIXENT_TRACE) +
                                      " -o a.exr --deep a.deep.exr --width 16 --spp 2");
    ASSERT_EQ(t.status, 0) << t.err;
    EXPECT_TRUE(t.err.empty()) << t.err;
    EXPECT_NE(t.out.find("Mrays/s"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("\nwrote a.deep.exr\nwrote a.exr\n"), std::string::npos)
        << t.out;
    const auto s = run_shell(dir, quote(PIXENT_SAMPLE) + " a.deep.exr -o spp.exr");
    ASSERT_EQ(s.status, 0) << s.err;
    EXPECT_TRUE(s.err.empty()) << s.err;
    EXPECT_NE(s.out.find("\nwrote spp.exr\n"), std::string::npos) << s.out;
    const auto r =
        run_shell(dir, quote(PIXENT_RENDER) + " -o out --width 16 --spp 2 --budget 2");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_NE(r.out.find("\nwrote out/final.deep.exr\n"), std::string::npos) << r.out;
    for (const auto* quiet : {"-o q.exr --width 8 --spp 1 --quiet"}) {
        const auto q = run_shell(dir, quote(PIXENT_TRACE) + " " + quiet);
        EXPECT_EQ(q.status, 0);
        EXPECT_TRUE(q.out.empty()) << q.out;
    }
}
