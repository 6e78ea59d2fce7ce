// Crash-safe outputs: no program writes over one of its inputs (same path, symlink,
// hard link); a run killed with SIGKILL leaves nothing at the target name; SIGINT stops
// cleanly (one line, exit 130, no output, no temporary file); a full disk gives one
// line and no partial output.
#include "tests/hardening/hardening_env.h"

#include <OpenImageIO/deepdata.h>
#include <OpenImageIO/imageio.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <unistd.h>

namespace pixent::test {
namespace {

// The temporary names of sampler/output_file.h: .NAME.tmp-PID-N.EXT
bool is_temporary(const std::string& name) {
    return !name.empty() && name[0] == '.' && name.find(".tmp-") != std::string::npos;
}

size_t temporaries(const fs::path& dir) {
    size_t n = 0;
    for (const std::string& name : listing(dir))
        n += is_temporary(name);
    return n;
}

// Three ways an output can name an input: its own path, a symlink, a hard link.
std::vector<fs::path> aliases_of(const fs::path& input, const fs::path& dir) {
    fs::create_symlink(input, dir / "symlink.exr");
    fs::create_hard_link(input, dir / "hardlink.exr");
    return {input, dir / "symlink.exr", dir / "hardlink.exr"};
}

void expect_one_line_error(const RunResult& r, const std::string& program,
                           int status = 1) {
    EXPECT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.status, status) << r.err;
    const auto err = lines(r.err);
    ASSERT_EQ(err.size(), 1u) << r.err;
    EXPECT_EQ(err[0].rfind(program + ": ", 0), 0u) << err[0];
}

// A small real deep file of pixent-trace's.
fs::path traced_deep(const fs::path& dir) {
    const fs::path deep = dir / "pass1.deep.exr";
    const auto r =
        run({program("pixent-trace"), cornell_box().string(), "--width", "16", "--height",
             "16", "--spp", "2", "--deep", deep.string(), "--quiet"});
    EXPECT_EQ(r.status, 0) << r.err;
    return deep;
}

TEST(OutputSafety, SampleRefusesToWriteOverItsInput) {
    const fs::path dir = scratch_dir();
    const fs::path deep = traced_deep(dir);
    const std::string before = read_text(deep);
    for (const fs::path& out : aliases_of(deep, dir)) {
        for (const char* option : {"-o", "--maps"}) {
            SCOPED_TRACE(out.string() + " " + option);
            expect_one_line_error(run({program("pixent-sample"), deep.string(), option,
                                       out.string(), "--quiet"}),
                                  "pixent-sample");
            EXPECT_EQ(read_text(deep), before);
        }
    }
}

TEST(OutputSafety, TraceRefusesToWriteOverItsInputs) {
    const fs::path dir = scratch_dir();
    const fs::path deep = traced_deep(dir);
    const fs::path map = dir / "spp.exr";
    ASSERT_EQ(
        run({program("pixent-sample"), deep.string(), "-o", map.string(), "--quiet"})
            .status,
        0);
    const std::string deep_bytes = read_text(deep), map_bytes = read_text(map);
    // The resumed deep file, as -o and as --deep.
    for (const fs::path& out : aliases_of(deep, dir))
        for (const char* option : {"-o", "--deep"}) {
            SCOPED_TRACE(out.string() + " " + option);
            expect_one_line_error(run({program("pixent-trace"), cornell_box().string(),
                                       "--spp-map", map.string(), "--resume",
                                       deep.string(), option, out.string(), "--quiet"}),
                                  "pixent-trace");
        }
    // The sample-count map and the scene.
    const fs::path map_link = dir / "map-symlink.exr",
                   map_hard = dir / "map-hardlink.exr";
    fs::create_symlink(map, map_link);
    fs::create_hard_link(map, map_hard);
    for (const fs::path& out : {map, map_link, map_hard}) {
        SCOPED_TRACE(out.string());
        expect_one_line_error(run({program("pixent-trace"), cornell_box().string(),
                                   "--spp-map", map.string(), "--width", "16", "--height",
                                   "16", "-o", out.string(), "--quiet"}),
                              "pixent-trace");
    }
    const fs::path scene_copy = dir / "scene.gltf";
    fs::copy_file(cornell_box(), scene_copy);
    fs::copy_file(cornell_box().parent_path() / "cornell-box.bin",
                  dir / "cornell-box.bin");
    fs::create_symlink(scene_copy, dir / "scene-symlink.png");
    fs::create_hard_link(scene_copy, dir / "scene-hardlink.png");
    const std::string scene_bytes = read_text(scene_copy);
    for (const fs::path& out :
         {scene_copy, dir / "scene-symlink.png", dir / "scene-hardlink.png"}) {
        SCOPED_TRACE(out.string());
        expect_one_line_error(
            run({program("pixent-trace"), scene_copy.string(), "--width", "8", "--height",
                 "8", "-o", out.string(), "--quiet"}),
            "pixent-trace");
    }
    EXPECT_EQ(read_text(deep), deep_bytes);
    EXPECT_EQ(read_text(map), map_bytes);
    EXPECT_EQ(read_text(scene_copy), scene_bytes);
}

// pixent-render writes into a folder: it refuses the scene's own folder, by its path
// or through a symlink (a folder cannot be hard-linked).
TEST(OutputSafety, RenderRefusesTheScenesFolder) {
    const fs::path dir = scratch_dir();
    const fs::path scene_dir = dir / "scene";
    fs::create_directories(scene_dir);
    fs::copy_file(cornell_box(), scene_dir / "cornell-box.gltf");
    fs::copy_file(cornell_box().parent_path() / "cornell-box.bin",
                  scene_dir / "cornell-box.bin");
    fs::create_directory_symlink(scene_dir, dir / "link");
    for (const fs::path& out : {scene_dir, dir / "link"}) {
        SCOPED_TRACE(out.string());
        expect_one_line_error(
            run({program("pixent-render"), (scene_dir / "cornell-box.gltf").string(),
                 "-o", out.string(), "--width", "8", "--height", "8", "--quiet"}),
            "pixent-render");
        EXPECT_EQ(listing(scene_dir),
                  (std::vector<std::string>{"cornell-box.bin", "cornell-box.gltf"}));
    }
}

// A render writing a large uncompressed deep file, long enough to be stopped partway.
std::vector<std::string> long_render(const fs::path& dir) {
    return {program("pixent-trace"),
            cornell_box().string(),
            "--width",
            "640",
            "--height",
            "480",
            "--spp",
            "64",
            "--deep-compression",
            "none",
            "--deep",
            (dir / "big.deep.exr").string(),
            "-o",
            (dir / "big.exr").string(),
            "--quiet"};
}

// True once a temporary file exists in `dir`: the program is writing its output (and
// has long installed its signal handler).
std::function<bool()> writing(const fs::path& dir) {
    return [dir] { return temporaries(dir) > 0; };
}

TEST(OutputSafety, SigkillLeavesNothingAtTheTargetNames) {
    const fs::path dir = scratch_dir();
    const auto r = run(long_render(dir), signal_when(writing(dir), 0.5, SIGKILL));
    ASSERT_EQ(r.signal, SIGKILL) << "the render ended before it was killed: " << r.err;
    EXPECT_FALSE(fs::exists(dir / "big.deep.exr"));
    EXPECT_FALSE(fs::exists(dir / "big.exr"));
    // Only temporary files may remain, under their hidden names.
    for (const std::string& name : listing(dir))
        EXPECT_TRUE(is_temporary(name)) << name;
}

TEST(OutputSafety, SigintStopsARenderCleanly) {
    const fs::path dir = scratch_dir();
    const auto r = run(long_render(dir), signal_when(writing(dir), 0.5, SIGINT));
    ASSERT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.status, 130);
    EXPECT_EQ(r.err, "pixent-trace: interrupted\n");
    EXPECT_TRUE(listing(dir).empty())
        << "left behind: " << listing(dir).size() << " files";
}

TEST(OutputSafety, SigintStopsTheWorkflowCleanly) {
    const fs::path dir = scratch_dir();
    const fs::path out = dir / "out";
    const auto r = run({program("pixent-render"), cornell_box().string(), "-o",
                        out.string(), "--width", "640", "--height", "480", "--spp", "64",
                        "--keep-deep", "all", "--quiet"},
                       signal_when(writing(out), 0.5, SIGINT));
    ASSERT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.status, 130);
    EXPECT_EQ(r.err, "pixent-render: interrupted\n");
    // Stopped in pass 1 (writing pass1.deep.exr, which --keep-deep all keeps), it
    // removes the folder it made and left empty.
    EXPECT_FALSE(fs::exists(out)) << "left behind: " << listing(out).size() << " files";
}

// A run holding DIR's lock, as pixent-render takes it (docs/hardening.md): the file
// DIR/.pixent.lock says "HOST PID", flock()ed while the run lasts.
std::string this_host() {
    char name[256] = {};
    ::gethostname(name, sizeof name - 1);
    return name;
}

TEST(OutputSafety, OneRunPerFolder) {
    const fs::path out = scratch_dir() / "out";
    fs::create_directories(out);
    const std::string lock = (out / ".pixent.lock").string();
    const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
    write_text(lock, this_host() + " " + std::to_string(::getpid()) + "\n");
    const std::vector<std::string> render = {program("pixent-render"),
                                             cornell_box().string(),
                                             "-o",
                                             out.string(),
                                             "--width",
                                             "8",
                                             "--passes",
                                             "2",
                                             "--quiet"};
    const auto held = run(render);
    expect_one_line_error(held, "pixent-render");
    EXPECT_EQ(held.err, "pixent-render: " + out.string() +
                            ": in use by another run (pid " + std::to_string(::getpid()) +
                            " on " + this_host() +
                            "); wait for it or give another folder\n");
    EXPECT_EQ(listing(out), std::vector<std::string>{".pixent.lock"});

    // The holder ends without removing its file, as a crash would: the lock is stale.
    ::close(fd);
    const auto after = run(render);
    EXPECT_EQ(after.status, 0) << after.err;
    EXPECT_TRUE(fs::exists(out / "final.exr"));
    EXPECT_FALSE(fs::exists(lock)); // removed at the end of the run
}

// A 1 MB tmpfs, mounted for the test (skipped where mounting is not permitted); a test
// may mount another size with mount_disk().
class FullDisk : public ::testing::Test {
protected:
    void SetUp() override {
        m_dir = scratch_dir();
        m_disk = m_dir / "disk";
        fs::create_directories(m_disk);
        if (!mount_disk(1 << 20))
            GTEST_SKIP() << "cannot mount a tmpfs here: " << std::strerror(errno);
    }
    void TearDown() override {
        if (m_mounted)
            ::umount(m_disk.c_str());
    }
    bool mount_disk(uintmax_t bytes) {
        if (m_mounted && ::umount(m_disk.c_str()) == 0)
            m_mounted = false;
        const std::string size = "size=" + std::to_string(bytes);
        m_mounted = ::mount("tmpfs", m_disk.c_str(), "tmpfs", 0, size.c_str()) == 0;
        return m_mounted;
    }
    fs::path m_dir, m_disk;
    bool m_mounted = false;
};

TEST_F(FullDisk, TraceFailsWithOneLineAndNoOutput) {
    const auto r = run({program("pixent-trace"), cornell_box().string(), "--width", "128",
                        "--height", "128", "--spp", "8", "--deep-compression", "none",
                        "--deep", (m_disk / "deep.exr").string(), "-o",
                        (m_disk / "image.exr").string(), "--quiet"});
    expect_one_line_error(r, "pixent-trace");
    EXPECT_NE(r.err.find("deep.exr"), std::string::npos) << r.err;
    EXPECT_TRUE(listing(m_disk).empty()) << listing(m_disk).size() << " files left";
}

// The deep file is written and committed while the image is encoded: a disk with room
// for the deep file but not for the image after it leaves neither.
TEST_F(FullDisk, TraceWhoseImageDoesNotFitAfterTheDeepFileLeavesNeither) {
    const std::vector<std::string> trace = {program("pixent-trace"),
                                            cornell_box().string(),
                                            "--width",
                                            "128",
                                            "--height",
                                            "128",
                                            "--spp",
                                            "2",
                                            "--quiet"};
    auto args = trace;
    args.insert(args.end(), {"--deep", (m_dir / "deep.exr").string(), "-o",
                             (m_dir / "image.exr").string()});
    ASSERT_EQ(run(args).status, 0);
    const uintmax_t deep_bytes = fs::file_size(m_dir / "deep.exr");
    const uintmax_t image_bytes = fs::file_size(m_dir / "image.exr");
    // Room for the deep file and two pages, not for the image (which is 170 kB).
    const uintmax_t page = 4096;
    ASSERT_GT(image_bytes, 4 * page);
    ASSERT_TRUE(mount_disk((deep_bytes + page - 1) / page * page + 2 * page));
    args = trace;
    args.insert(args.end(), {"--deep", (m_disk / "deep.exr").string(), "-o",
                             (m_disk / "image.exr").string()});
    const auto r = run(args);
    expect_one_line_error(r, "pixent-trace");
    EXPECT_NE(r.err.find("image.exr"), std::string::npos) << r.err;
    EXPECT_TRUE(listing(m_disk).empty()) << listing(m_disk).size() << " files left";
}

TEST_F(FullDisk, SampleFailsWithOneLineAndNoOutput) {
    const auto t = run({program("pixent-trace"), cornell_box().string(), "--width", "128",
                        "--height", "128", "--spp", "2", "--deep",
                        (m_dir / "in.exr").string(), "--quiet"});
    ASSERT_EQ(t.status, 0) << t.err;
    // 128 x 128 pixels of 32 float channels: 2 MB of maps for a 1 MB disk.
    const auto r = run({program("pixent-sample"), (m_dir / "in.exr").string(), "--maps",
                        (m_disk / "maps.exr").string(), "-o",
                        (m_disk / "spp.exr").string(), "--quiet"});
    expect_one_line_error(r, "pixent-sample");
    EXPECT_TRUE(listing(m_disk).empty()) << listing(m_disk).size() << " files left";
}

TEST_F(FullDisk, RenderFailsWithOneLineAndNoPartialOutput) {
    const auto r = run({program("pixent-render"), cornell_box().string(), "-o",
                        (m_disk / "out").string(), "--width", "128", "--height", "128",
                        "--spp", "8", "--quiet"});
    expect_one_line_error(r, "pixent-render");
    EXPECT_EQ(temporaries(m_disk / "out"), 0u);
    EXPECT_FALSE(fs::exists(m_disk / "out/final.exr"));
}

// Every file under `dir` is whole: no temporary name, every image read back to its
// last pixel, every text file ending in a newline.
void expect_every_file_whole(const fs::path& dir) {
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
        if (!e.is_regular_file() || e.path().filename() == "pad")
            continue;
        const std::string name = e.path().filename().string();
        EXPECT_FALSE(is_temporary(name)) << e.path();
        const std::string ext = e.path().extension().string();
        if (ext == ".exr" || ext == ".png") {
            // ImageInput, not ImageBuf: the image cache would keep the file open, and
            // the disk could not be unmounted.
            auto in = OIIO::ImageInput::open(e.path().string());
            ASSERT_TRUE(in) << e.path() << ": " << OIIO::geterror();
            bool read = false;
            if (in->spec().deep) {
                OIIO::DeepData deep;
                read = in->read_native_deep_image(0, 0, deep);
            } else {
                std::vector<float> pixels(in->spec().image_pixels() *
                                          size_t(in->spec().nchannels));
                read = in->read_image(0, 0, 0, -1, OIIO::TypeDesc::FLOAT, pixels.data());
            }
            EXPECT_TRUE(read) << e.path() << ": " << in->geterror();
            in->close();
        } else {
            const std::string text = read_text(e.path());
            EXPECT_TRUE(!text.empty() && text.back() == '\n') << e.path();
        }
    }
}

// A run on a disk with `free` bytes left: it succeeds with every output whole, or fails
// in one line naming the cause and leaves no broken file. Returns whether it failed.
bool run_on_nearly_full_disk(const fs::path& disk, uintmax_t size, uintmax_t free,
                             const std::vector<std::string>& argv,
                             const std::string& tool) {
    SCOPED_TRACE(tool + " with " + std::to_string(free) + " bytes free");
    write_text(disk / "pad", std::string(size - free, '\0'));
    const auto r = run(argv);
    EXPECT_EQ(r.signal, 0) << r.err;
    if (r.status != 0) {
        EXPECT_EQ(r.status, 1) << r.err;
        const auto err = lines(r.err);
        EXPECT_EQ(err.size(), 1u) << r.err;
        EXPECT_NE(r.err.find(": cannot write: no space left on device"),
                  std::string::npos)
            << r.err;
    }
    expect_every_file_whole(disk);
    for (const auto& e : fs::directory_iterator(disk))
        if (e.path().filename() != "pad")
            fs::remove_all(e.path());
    return r.status != 0;
}

// The disk is filled to leave 4 KB, 8 KB, ... free: OIIO's PNG writer and OpenEXR's
// file stream used to leave a short file under the final name, and exit 0.
TEST_F(FullDisk, ANearlyFullDiskNeverLeavesABrokenFile) {
    const uintmax_t size = 256 << 10, page = 4096;
    ASSERT_TRUE(mount_disk(size));
    const std::string trace = program("pixent-trace"), scene = cornell_box().string();
    int failed = 0, runs = 0;
    for (uintmax_t free = page; free <= 48 * page; free += 4 * page) {
        for (const std::string ext : {".png", ".exr"}) {
            failed += run_on_nearly_full_disk(m_disk, size, free,
                                              {trace, scene, "--width", "128", "--spp",
                                               "1", "-o", (m_disk / ("x" + ext)).string(),
                                               "--quiet"},
                                              "pixent-trace -o x" + ext);
            ++runs;
        }
        failed += run_on_nearly_full_disk(m_disk, size, free,
                                          {program("pixent-render"), scene, "-o",
                                           (m_disk / "r").string(), "--keep-deep", "none",
                                           "--passes", "2", "--width", "16", "--quiet"},
                                          "pixent-render");
        ++runs;
    }
    // Some runs found the disk full, and the runs with the most room did not.
    EXPECT_GT(failed, 0);
    EXPECT_LT(failed, runs);
}

TEST_F(FullDisk, SamplePicturesOnANearlyFullDiskAreWholeOrAbsent) {
    const fs::path deep = traced_deep(m_dir);
    const uintmax_t size = 128 << 10, page = 4096;
    ASSERT_TRUE(mount_disk(size));
    int failed = 0, runs = 0;
    for (uintmax_t free = page; free <= 28 * page; free += 3 * page, ++runs)
        failed += run_on_nearly_full_disk(m_disk, size, free,
                                          {program("pixent-sample"), deep.string(),
                                           "--png", (m_disk / "png").string(), "--quiet"},
                                          "pixent-sample --png");
    EXPECT_GT(failed, 0);
    EXPECT_LT(failed, runs);
}

} // namespace
} // namespace pixent::test
