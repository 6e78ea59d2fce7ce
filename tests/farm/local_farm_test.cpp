// pixent-render --slurm without a cluster: tests/farm/fake_sbatch runs each job at once,
// in order, so that the job graph, the regions' steps and the merge are checked by the
// ordinary suite. The real cluster's tests (tests/farm/run_farm_tests) add the
// scheduler: --wait, a cancelled task, afterok.
#include "tests/support/flat_contents.h"
#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <OpenImageIO/imagebuf.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

using pixent::test::quote;
using pixent::test::read_text;
using pixent::test::run_shell;

const std::string kScene =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

std::string render(const fs::path& out, const std::string& args) {
    return quote(PIXENT_RENDER) + " " + quote(kScene) + " -o " + quote(out.string()) +
           " --width 48 --height 32 --spp 4 --budget 6 --max-spp 9 --seed 5 " + args +
           " 2>&1";
}

std::string farm(const fs::path& out, const std::string& args) {
    return render(out, "--slurm --sbatch " + quote(PIXENT_FAKE_SBATCH) + " " + args);
}

// One machine's run into `dir`, moved to `dir`-one: the farm's run then writes the same
// folder name, which spp.exr's pixent:source records.
fs::path one_machine(const fs::path& dir, const std::string& args) {
    const auto r = run_shell(render(dir, "--quiet " + args));
    EXPECT_EQ(r.status, 0) << r.out;
    const fs::path one = dir.string() + "-one";
    fs::rename(dir, one);
    return one;
}

void expect_same_files(const fs::path& one, const fs::path& dir) {
    for (const char* f : {"final.exr", "pass1.exr"}) {
        const std::string a = pixent::test::flat_contents(one / f),
                          b = pixent::test::flat_contents(dir / f);
        EXPECT_FALSE(a.empty()) << f;
        EXPECT_TRUE(a == b) << f << " differs from one machine's";
    }
    for (const char* f :
         {"maps.exr", "spp.exr", "png/spp.png", "png/sigma3.png", "png/final.png"}) {
        const std::string a = read_text(one / f), b = read_text(dir / f);
        EXPECT_FALSE(a.empty()) << f;
        EXPECT_TRUE(a == b) << f << " differs from one machine's";
    }
}

// The farm's files against one machine's for a cut of the frame.
void expect_same_bytes(const std::string& regions, const std::string& passes) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    const fs::path one = one_machine(dir, "--passes " + passes);
    const auto r = run_shell(farm(dir, regions + " --passes " + passes));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("squeue -j "), std::string::npos) << r.out;
    expect_same_files(one, dir);
}

// Even and uneven cuts: 48 = 16 + 16 + 16, 32 = 10 + 11 + 11, 48 = 32 + 16
TEST(LocalFarm, SameBytesAsOneMachineIn3x2Regions) {
    expect_same_bytes("--regions 3x2", "2");
}
TEST(LocalFarm, SameBytesAsOneMachineIn2x3RegionsAnd3Passes) {
    expect_same_bytes("--regions 2x3", "3");
}
TEST(LocalFarm, SameBytesAsOneMachineInRegionsOf32x20) {
    expect_same_bytes("--region-size 32,20", "2");
}

TEST(LocalFarm, ARerunTracesOnlyTheRegionsWhoseFilesAreMissingOrTruncated) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    const fs::path one = one_machine(dir, "");
    ASSERT_EQ(run_shell(farm(dir, "--regions 3x2")).status, 0);

    // Complete: nothing to submit
    auto r = run_shell(farm(dir, "--regions 3x2"));
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("complete already, nothing to submit"), std::string::npos)
        << r.out;

    // A region file cut short by hand is traced again, and the merge made again
    const fs::path cut = dir / "regions/r-2-1.pass2.exr";
    const auto size = fs::file_size(cut);
    fs::resize_file(cut, size / 2);
    fs::remove(dir / "final.exr");
    r = run_shell(farm(dir, "--regions 3x2"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("submitted pass2 "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("(1 region) merge "), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("pass1 "), std::string::npos) << r.out;
    EXPECT_EQ(fs::file_size(cut), size);
    expect_same_files(one, dir);

    // Other options in the same folder are refused
    r = run_shell(farm(dir, "--regions 2x2"));
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.out.find("holds a farm run of other options"), std::string::npos)
        << r.out;
}

// A file changed in place, at its size, no longer matches its marker's CRC-32: its step
// is done again (only the size was compared before).
TEST(LocalFarm, ARerunRedoesTheStepWhoseFileChangedAtTheSameSize) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    const fs::path one = one_machine(dir, "");
    ASSERT_EQ(run_shell(farm(dir, "--regions 3x2")).status, 0);

    // One byte of the last chunk's pixel data flipped
    const fs::path changed = dir / "regions/r-0-1.pass2.exr";
    std::string bytes = pixent::test::read_text(changed);
    ASSERT_GT(bytes.size(), 16u);
    bytes[bytes.size() - 5] = char(bytes[bytes.size() - 5] ^ 0x40);
    pixent::test::write_text(changed, bytes);

    fs::remove(dir / "final.exr");
    const auto r = run_shell(farm(dir, "--regions 3x2"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("submitted pass2 "), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("pass1 "), std::string::npos) << r.out;
    expect_same_files(one, dir);
}

// pixent-sample takes a region's deep file as any other: its maps are the region's
// maps file of the farm, pixel for pixel, at the region's data window.
TEST(LocalFarm, PixentSampleReadsARegionsDeepFile) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    ASSERT_EQ(run_shell(farm(dir, "--regions 3x2")).status, 0);
    const fs::path deep = dir / "regions/r-1-1.pass1.deep.exr";
    const fs::path maps = pixent::test::scratch_dir() / "maps.exr";
    const fs::path spp = pixent::test::scratch_dir() / "spp.exr";
    const auto r =
        run_shell(quote(PIXENT_SAMPLE) + " " + quote(deep.string()) + " --maps " +
                  quote(maps.string()) + " -o " + quote(spp.string()) + " --quiet 2>&1");
    ASSERT_EQ(r.status, 0) << r.out;
    OIIO::ImageBuf sampled(maps.string()),
        farmed((dir / "regions/r-1-1.maps1.exr").string());
    ASSERT_TRUE(sampled.read() && farmed.read()) << sampled.geterror();
    const OIIO::ImageSpec& s = sampled.spec();
    EXPECT_EQ(s.x, 16);
    EXPECT_EQ(s.y, 16);
    EXPECT_EQ(s.width, 16);
    EXPECT_EQ(s.height, 16);
    EXPECT_EQ(s.full_width, 48);
    EXPECT_EQ(s.full_height, 32);
    ASSERT_EQ(s.nchannels, farmed.nchannels());
    for (int y = s.y; y < s.y + s.height; ++y)
        for (int x = s.x; x < s.x + s.width; ++x)
            for (int c = 0; c < s.nchannels; ++c)
                ASSERT_EQ(sampled.getchannel(x, y, 0, c), farmed.getchannel(x, y, 0, c))
                    << s.channelnames[size_t(c)] << " at " << x << "," << y;
    OIIO::ImageBuf map(spp.string());
    ASSERT_TRUE(map.read()) << map.geterror();
    EXPECT_EQ(map.spec().x, 16);
    EXPECT_EQ(map.spec().width, 16);
}

// A region's pass-1 deep file cut short between pass 1 and pass 2 (fake_sbatch runs the
// cut just before the pass2 job): pass 2 of that region fails reading it, and the
// message names pass 2's job and log, which hold the error, and the file that changed.
TEST(LocalFarm, AFailedStepIsNamedWithItsOwnLog) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    const fs::path cut = dir / "regions/r-0-0.pass1.deep.exr";
    const auto r = run_shell("FAKE_SBATCH_BEFORE_JOB=pixent-pass2 FAKE_SBATCH_BEFORE=" +
                             quote("truncate -s 2000 " + quote(cut.string())) + " " +
                             farm(dir, "--regions 3x2 --passes 2 --wait"));
    EXPECT_EQ(r.status, 1) << r.out;
    const std::string logs = (dir / "regions/logs").string();
    EXPECT_NE(r.out.find("pass 2 of region r-0-0 did not complete (job "),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("log " + logs + "/pass2-0.log)"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("pass1-0.log"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(cut.string() + ": changed since its step"), std::string::npos)
        << r.out;
    const std::string log = read_text(logs + "/pass2-0.log");
    EXPECT_NE(log.find(cut.string()), std::string::npos) << log;
}

// While the graph's jobs are queued (fake_sbatch holds them, its squeue lists them), a
// one-machine run into the folder is refused, naming the jobs and who submitted them;
// the jobs' own steps still run, and the merge, the last, frees the folder.
TEST(LocalFarm, QueuedJobsHoldTheFolder) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    const std::string queue = (pixent::test::scratch_dir() / "queue").string();
    const std::string held = "FAKE_SBATCH_QUEUE=" + quote(queue) + " ";
    auto r = run_shell(held + farm(dir, "--regions 3x2"));
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("submitted pass1 101 (6 regions) alloc1 102 pass2 103 (6 "
                         "regions) alloc2 104 pass3 105 (6 regions) merge 106"),
              std::string::npos)
        << r.out;
    // The record names the submitting process, by its pid (the only run of this test
    // writing it) and this machine's name
    const std::string record = read_text(dir / ".pixent.farm");
    const auto at = record.find("\npid ");
    ASSERT_NE(at, std::string::npos) << record;
    const long submitter = std::stol(record.substr(at + 5));
    EXPECT_GT(submitter, 0);
    char name[256] = "";
    ::gethostname(name, sizeof name - 1);
    const std::string host = name;
    EXPECT_NE(record.find("\nhost " + host + "\n"), std::string::npos) << record;
    const std::string before = read_text(dir / "regions/settings.txt");

    // A one-machine run, with or without --force, is refused in one line
    for (const char* force : {"", "--force"}) {
        r = run_shell(held + render(dir, force));
        EXPECT_EQ(r.status, 1) << r.out;
        EXPECT_EQ(
            r.out,
            "pixent-render: " + dir.string() +
                ": in use by the farm jobs 101,102,103,104,105,106 of pixent-render "
                "--slurm (pid " +
                std::to_string(submitter) + " on " + host +
                "); wait for them or scancel them\n");
        EXPECT_FALSE(fs::exists(dir / "final.exr"));
        EXPECT_EQ(read_text(dir / "regions/settings.txt"), before);
    }

    // The jobs run: the steps are not held, and the merge frees the folder
    r = run_shell(held + quote(PIXENT_FAKE_SBATCH) + " --run-queue 2>&1");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(fs::exists(dir / "final.exr"));
    EXPECT_FALSE(fs::exists(dir / ".pixent.farm"));
    r = run_shell(held + render(dir, ""));
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("holds the results of an earlier run"), std::string::npos)
        << r.out;
}

// Jobs that ended without the merge (cancelled, failed) hold nothing: squeue no longer
// lists them, and a one-machine run takes the folder.
TEST(LocalFarm, JobsThatEndedHoldNothing) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    const std::string queue = (pixent::test::scratch_dir() / "queue").string();
    const std::string held = "FAKE_SBATCH_QUEUE=" + quote(queue) + " ";
    ASSERT_EQ(run_shell(held + farm(dir, "--regions 3x2")).status, 0);
    pixent::test::write_text(queue, ""); // scancel
    EXPECT_TRUE(fs::exists(dir / ".pixent.farm"));
    const auto r = run_shell(held + render(dir, "--quiet"));
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(fs::exists(dir / "final.exr"));
}

TEST(LocalFarm, OptionsThatNeedSlurmOrAGridAreUsageErrors) {
    const fs::path dir = pixent::test::scratch_dir() / "out";
    auto r = run_shell(render(dir, "--regions 3x2"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("--regions, --region-size, --wait need --slurm"),
              std::string::npos)
        << r.out;
    r = run_shell(farm(dir, ""));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("--slurm needs one of --regions NxM and --region-size W,H"),
              std::string::npos)
        << r.out;
    r = run_shell(farm(dir, "--regions 3by2"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("--regions: '3by2' is not NxM"), std::string::npos) << r.out;
    // The farm keeps every region's deep files whatever --keep-deep would say
    for (const char* keep : {"final", "all"}) {
        r = run_shell(farm(dir, std::string("--regions 3x2 --keep-deep ") + keep));
        EXPECT_EQ(r.status, 2) << keep;
        EXPECT_NE(r.out.find(std::string("--keep-deep ") + keep +
                             ": with --slurm the regions' deep files are kept"),
                  std::string::npos)
            << r.out;
    }
    r = run_shell(farm(dir, "--regions 49x1"));
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.out.find("at most one pixel a region of the 48x32 frame"),
              std::string::npos)
        << r.out;
}

} // namespace
