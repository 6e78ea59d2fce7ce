// Counts read from a file or an option: each is checked against --max-spp and the
// memory limit before anything is allocated or written. A refusal is one line
// "program: file: problem", exit status 1, and the output folder is left as it was.
#include "tests/hardening/hardening_env.h"

#include <gtest/gtest.h>

namespace pixent::test {
namespace {

void expect_refused(const RunResult& r, const std::string& prefix,
                    const std::string& words) {
    EXPECT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.status, 1) << r.err;
    const auto err = lines(r.err);
    ASSERT_EQ(err.size(), 1u) << r.err;
    EXPECT_EQ(err[0].rfind(prefix, 0), 0u) << err[0];
    EXPECT_NE(err[0].find(words), std::string::npos) << err[0];
}

std::vector<std::string> trace_map(const fs::path& map, const fs::path& out) {
    return {program("pixent-trace"),
            cornell_box().string(),
            "--spp-map",
            map.string(),
            "-o",
            (out / "r.exr").string(),
            "--deep",
            (out / "r.deep.exr").string(),
            "--width",
            "16",
            "--height",
            "16",
            "--quiet"};
}

// 10^9 and 2^31 are floats exactly; either is far over the default --max-spp of 1024.
TEST(Counts, SppMapCountAboveMaxSppIsRefusedBeforeAnyFile) {
    const fs::path dir = scratch_dir();
    fs::create_directory(dir / "o");
    for (const uint32_t count : {1000000000u, 2147483648u}) {
        const fs::path map = dir / "big.exr";
        write_spp_map_with(map, 16, 16, 8, 4, 3, count, false);
        expect_refused(run(trace_map(map, dir / "o")), "pixent-trace: " + map.string(),
                       "spp value " + std::to_string(count) +
                           " at pixel (4, 3) is more than --max-spp 1024");
        EXPECT_TRUE(listing(dir / "o").empty());
    }
}

// 4294967295 in a UINT channel, which a read through float turns into 2^32.
TEST(Counts, UintSppMapOfAllOnesIsRefused) {
    const fs::path dir = scratch_dir();
    fs::create_directory(dir / "o");
    const fs::path map = dir / "u32.exr";
    write_spp_map_with(map, 16, 16, 8, 4, 3, 4294967295u, true);
    expect_refused(run(trace_map(map, dir / "o")), "pixent-trace: " + map.string(),
                   "spp value 4294967295 at pixel (4, 3) is more than --max-spp 1024");
    EXPECT_TRUE(listing(dir / "o").empty());
}

// A UINT map within the cap is read exactly: 8 rays everywhere but 1000 at (4, 3).
TEST(Counts, UintSppMapIsReadExactly) {
    const fs::path dir = scratch_dir();
    fs::create_directory(dir / "o");
    const fs::path map = dir / "u32.exr";
    write_spp_map_with(map, 16, 16, 8, 4, 3, 1000, true);
    auto argv = trace_map(map, dir / "o");
    argv.pop_back(); // --quiet: the summary counts the rays
    const auto r = run(argv);
    ASSERT_EQ(r.status, 0) << r.err;
    // 255 pixels of 8 and one of 1000 camera rays.
    EXPECT_NE(r.out.find("(3040 camera"), std::string::npos) << r.out;
}

// Within --max-spp 2000000000, but one block of the 16 rows (64 rows a block, at 16
// pixels a row) holds 255 * 8 + 10^9 = 1000002040 rays: over 1 GB at 88 bytes a ray.
TEST(Counts, SppMapOverTheMemoryLimitIsRefusedBeforeAnyFile) {
    const fs::path dir = scratch_dir();
    fs::create_directory(dir / "o");
    const fs::path map = dir / "big.exr";
    write_spp_map_with(map, 16, 16, 8, 4, 3, 1000000000u, false);
    auto argv = trace_map(map, dir / "o");
    argv.insert(argv.end(), {"--max-spp", "2000000000", "--max-memory", "1G"});
    expect_refused(run(argv), "pixent-trace: " + map.string(),
                   "sample-count map asks for 1000002040 rays in rows 0 to 15, more "
                   "than the memory limit allows");
    EXPECT_TRUE(listing(dir / "o").empty());
}

// The same map resuming a pass of 8 rays, under the default limit (half of physical
// memory; 10^9 rays of at least 176 bytes are 176 GB).
TEST(Counts, ResumedPassOverTheMemoryLimitIsRefusedBeforeAnyFile) {
    const fs::path dir = scratch_dir();
    fs::create_directory(dir / "o");
    const fs::path pass1 = dir / "pass1.deep.exr";
    const auto first =
        run({program("pixent-trace"), cornell_box().string(), "--spp", "8", "--width",
             "16", "--height", "16", "--deep", pass1.string(), "--quiet"});
    ASSERT_EQ(first.status, 0) << first.err;
    const fs::path map = dir / "big.exr";
    write_spp_map_with(map, 16, 16, 8, 4, 3, 1000000000u, false);
    auto argv = trace_map(map, dir / "o");
    argv.insert(argv.end(), {"--resume", pass1.string(), "--max-spp", "2000000000"});
    expect_refused(run(argv), "pixent-trace: " + map.string(),
                   "more than the memory limit allows");
    EXPECT_TRUE(listing(dir / "o").empty());
    write_spp_map_with(map, 16, 16, 8, 4, 3, 1000000000u, false);
    argv = trace_map(map, dir / "o");
    argv.insert(argv.end(), {"--resume", pass1.string()});
    expect_refused(run(argv), "pixent-trace: " + map.string(), "more than --max-spp");
    EXPECT_TRUE(listing(dir / "o").empty());
}

TEST(Counts, SppAboveMaxSppIsRefused) {
    const fs::path dir = scratch_dir();
    const auto r = run({program("pixent-trace"), "--spp", "2000", "-o",
                        (dir / "x.exr").string(), "--width", "8"});
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("--spp 2000 is more than --max-spp 1024"), std::string::npos)
        << r.err;
    EXPECT_TRUE(listing(dir).empty());
}

// 0 used to switch the limit off.
TEST(Counts, MaxMemoryOfZeroIsRefused) {
    const fs::path dir = scratch_dir();
    for (const std::string tool : {"pixent-trace", "pixent-sample", "pixent-render"}) {
        const fs::path out = dir / (tool == "pixent-render" ? "y" : "y.exr");
        const auto r = run({program(tool), "x", "-o", out.string(), "--max-memory", "0"});
        EXPECT_EQ(r.status, 2) << tool << ": " << r.err;
        EXPECT_NE(r.err.find("--max-memory: '0' is not a size above 0"),
                  std::string::npos)
            << r.err;
    }
    EXPECT_TRUE(listing(dir).empty());
}

// A limit that allows what the machine cannot give: 10^10 pixels of 36 bytes under a
// 4 GB address space. The allocation fails; the program says so in one line and
// leaves no temporary file. (Not under ASan, whose shadow memory needs more.)
TEST(Counts, AllocationThatFailsIsOneLineAndLeavesNothing) {
    const fs::path dir = scratch_dir();
    fs::create_directory(dir / "o");
    const auto r = run_shell(
        "ulimit -v 4194304 && exec " + quote(program("pixent-trace")) + " " +
        quote(cornell_box().string()) + " -o " + quote((dir / "o/x.exr").string()) +
        " --deep " + quote((dir / "o/x.deep.exr").string()) +
        " --width 100000 --height 100000 --max-memory 1000G --quiet");
    EXPECT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(r.err, "pixent-trace: out of memory\n");
    EXPECT_TRUE(listing(dir / "o").empty());
}

} // namespace
} // namespace pixent::test
