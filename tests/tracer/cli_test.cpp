// pixent-trace as a user runs it: help, version, errors, outputs that do not
// depend on the thread count, temporary files that never stay behind.
#include "sampler/format/deep_reader.h"
#include "tests/support/run.h"
#include "tests/support/scratch.h"
#include "tests/tracer/gltf_fixture.h"

#include <OpenImageIO/imagebuf.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <tuple>

namespace {

namespace fs = std::filesystem;
using pixent::test::quote;
using pixent::test::run_shell;

std::string trace_exe() {
    return quote(PIXENT_TRACE_EXE);
}

const std::string kBox =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

class CliTest : public ::testing::Test {
protected:
    void SetUp() override { m_dir = pixent::test::scratch_dir(); }
    std::vector<std::string> files() const {
        std::vector<std::string> names;
        for (const auto& e : fs::directory_iterator(m_dir))
            names.push_back(e.path().filename().string());
        std::sort(names.begin(), names.end());
        return names;
    }
    fs::path m_dir;
};

std::vector<float> pixels(const std::string& path) {
    OIIO::ImageBuf img(path);
    std::vector<float> v;
    if (!img.read())
        return v;
    v.resize(size_t(img.spec().image_pixels()) * size_t(img.nchannels()));
    img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, v.data());
    return v;
}

size_t line_count(const std::string& s) {
    return size_t(std::count(s.begin(), s.end(), '\n'));
}

TEST_F(CliTest, HelpStartsWithUsageAndShowsAnExample) {
    const auto r = run_shell(m_dir, trace_exe() + " --help");
    EXPECT_EQ(r.status, 0);
    EXPECT_EQ(r.out.rfind("Usage:", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("pixent-trace scene.gltf -o"), std::string::npos);
    EXPECT_NE(r.out.find("--deep-compression"), std::string::npos);
}

TEST_F(CliTest, Version) {
    const auto r = run_shell(m_dir, trace_exe() + " --version");
    EXPECT_EQ(r.status, 0);
    EXPECT_EQ(r.out.rfind("pixent-trace ", 0), 0u) << r.out;
}

TEST_F(CliTest, MissingSceneIsOneLineAndNoOutput) {
    const auto r = run_shell(
        m_dir, trace_exe() + " no-such-scene.gltf -o out.exr --deep out.deep.exr");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(line_count(r.err), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("pixent-trace: no-such-scene.gltf: ", 0), 0u) << r.err;
    EXPECT_TRUE(files().empty());
}

TEST_F(CliTest, BrokenSceneIsOneLineAndNoOutput) {
    std::ofstream(m_dir / "broken.gltf")
        << "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [";
    const auto r = run_shell(m_dir, trace_exe() + " broken.gltf -o out.png");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(line_count(r.err), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("pixent-trace: broken.gltf: ", 0), 0u) << r.err;
    EXPECT_EQ(files(), std::vector<std::string>{"broken.gltf"});
}

TEST_F(CliTest, BadUsageExitsTwo) {
    EXPECT_EQ(run_shell(m_dir, trace_exe() + " --spp").status, 2);
    EXPECT_EQ(run_shell(m_dir, trace_exe() + " " + quote(kBox)).status,
              2); // nothing to write
    EXPECT_EQ(
        run_shell(m_dir, trace_exe() + " " + quote(kBox) + " -o a.exr --background 1,2")
            .status,
        2);
    EXPECT_EQ(run_shell(m_dir, trace_exe() + " " + quote(kBox) +
                                   " -o a.exr --deep-compression piz")
                  .status,
              2);
    EXPECT_TRUE(files().empty());
}

// A mistyped or out-of-range number: exit status 2, one line naming the flag and the
// value, and no output.
TEST_F(CliTest, BadNumbersExitTwoWithOneLineNamingFlagAndValue) {
    const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
        {"--width abc -o a.exr", "--width", "abc"},
        {"--width=abc -o a.exr", "--width", "abc"},
        {"--spp abc --deep d.exr", "--spp", "abc"},
        {"--spp 0 --deep d.exr", "--spp", "0"},
        {"--spp 2.5 -o a.exr", "--spp", "2.5"},
        {"--width 64x -o a.exr", "--width", "64x"},
        {"--width 0 -o a.exr", "--width", "0"},
        {"--height 0 -o a.exr", "--height", "0"},
        {"--width -5 -o a.exr", "--width", "-5"},
        {"--seed -1 -o a.exr", "--seed", "-1"},
        {"--max-depth two -o a.exr", "--max-depth", "two"},
        {"--threads -1 -o a.exr", "--threads", "-1"},
        {"--threads=4x -o a.exr", "--threads", "4x"},
        {"--max-memory 3Q -o a.exr", "--max-memory", "3Q"},
    };
    for (const auto& [args, flag, value] : cases) {
        SCOPED_TRACE(args);
        const auto r = run_shell(m_dir, trace_exe() + " " + quote(kBox) + " " + args);
        EXPECT_EQ(r.status, 2);
        ASSERT_EQ(line_count(r.err), 1u) << r.err;
        EXPECT_EQ(r.err.rfind("pixent-trace: " + flag + ": '" + value + "' is not ", 0),
                  0u)
            << r.err;
        EXPECT_TRUE(files().empty());
    }
    const auto r = run_shell(m_dir, trace_exe() + " --width -5 -o a.exr");
    EXPECT_EQ(r.err,
              "pixent-trace: --width: '-5' is not a positive integer (see --help)\n");
}

TEST_F(CliTest, EqualsSignAndShortHelp) {
    const auto h = run_shell(m_dir, trace_exe() + " -h");
    EXPECT_EQ(h.status, 0);
    EXPECT_EQ(h.out, run_shell(m_dir, trace_exe() + " --help").out);
    EXPECT_EQ(h.out.rfind("Usage:", 0), 0u) << h.out;
    const auto r = run_shell(
        m_dir, trace_exe() + " -o box.png --width=12 --height=8 --spp=1 --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    OIIO::ImageBuf png((m_dir / "box.png").string());
    ASSERT_TRUE(png.read()) << png.geterror();
    EXPECT_EQ(png.spec().width, 12);
    EXPECT_EQ(png.spec().height, 8);
}

TEST_F(CliTest, RefusesToWriteOverTheScene) {
    fs::copy_file(kBox, m_dir / "box.gltf");
    fs::copy_file(fs::path(kBox).parent_path() / "cornell-box.bin",
                  m_dir / "cornell-box.bin");
    const std::string before = pixent::test::read_text(m_dir / "box.gltf");
    const auto r =
        run_shell(m_dir, trace_exe() + " box.gltf --deep box.gltf --spp 1 --width 8");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(line_count(r.err), 1u) << r.err;
    EXPECT_EQ(pixent::test::read_text(m_dir / "box.gltf"), before);
}

TEST_F(CliTest, DefaultSceneRendersWithSummaryLine) {
    const auto r = run_shell(m_dir, trace_exe() + " -o box.png --width 16 --spp 2");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("Mrays/s"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.substr(r.out.find('\n')), "\nwrote box.png\n") << r.out;
    EXPECT_EQ(files(), std::vector<std::string>{"box.png"});
    OIIO::ImageBuf png((m_dir / "box.png").string());
    ASSERT_TRUE(png.read()) << png.geterror();
    EXPECT_EQ(png.spec().width, 16);
    EXPECT_EQ(png.spec().height, 16); // the box's camera has aspect ratio 1
    EXPECT_EQ(png.spec().format, OIIO::TypeDesc::UINT8);
    const auto q =
        run_shell(m_dir, trace_exe() + " -o box2.exr --width 16 --spp 2 --quiet");
    EXPECT_EQ(q.status, 0);
    EXPECT_TRUE(q.err.empty()) << q.err;
}

TEST_F(CliTest, ThreadCountDoesNotChangeTheFiles) {
    std::string common = " ";
    common += quote(kBox);
    common += " --width 40 --height 30 --spp 4 --seed 5 --quiet";
    ASSERT_EQ(run_shell(m_dir, trace_exe() + common +
                                   " --threads 1 -o t1.exr --deep t1.deep.exr")
                  .status,
              0);
    ASSERT_EQ(run_shell(m_dir, trace_exe() + common +
                                   " --threads 2 -o t2.exr --deep t2.deep.exr")
                  .status,
              0);
    const std::string d1 = pixent::test::read_text(m_dir / "t1.deep.exr");
    EXPECT_GT(d1.size(), 1000u);
    EXPECT_TRUE(d1 == pixent::test::read_text(m_dir / "t2.deep.exr"))
        << "deep files differ";
    // The flat files carry OIIO's DateTime; their pixels must be bit-identical
    EXPECT_TRUE(pixels((m_dir / "t1.exr").string()) ==
                pixels((m_dir / "t2.exr").string()))
        << "flat pixels differ";
    // A different seed gives different rays
    ASSERT_EQ(
        run_shell(m_dir, trace_exe() + " " + quote(kBox) +
                             " --width 40 --height 30 --spp 4 --seed 6 --quiet -o s6.exr")
            .status,
        0);
    EXPECT_FALSE(pixels((m_dir / "t1.exr").string()) ==
                 pixels((m_dir / "s6.exr").string()));
    EXPECT_EQ(files(), (std::vector<std::string>{"s6.exr", "t1.deep.exr", "t1.exr",
                                                 "t2.deep.exr", "t2.exr"}));
}

// Every sample of a deep file, chunk by chunk, channel by channel.
std::vector<std::vector<float>> deep_samples(const std::string& path) {
    std::vector<std::vector<float>> all;
    auto reader = pixent::DeepReader::open(path, pixent::DeepReaderOptions{});
    EXPECT_TRUE(reader) << (reader ? std::string() : reader.error());
    if (!reader)
        return all;
    pixent::DeepChunk chunk;
    for (int i = 0; i < (*reader)->chunk_count(); ++i) {
        EXPECT_TRUE((*reader)->read_chunk(i, chunk));
        all.emplace_back(chunk.offsets.begin(), chunk.offsets.end());
        for (const auto& c : chunk.channels)
            all.push_back(c);
    }
    return all;
}

TEST_F(CliTest, DeepFilesDeflateThroughIgzipAndReadWithZlib) {
    // pixent-trace's OpenEXR deflates through igzip (sampler/zlib_oneshot.cpp);
    // PIXENT_ZLIB=libdeflate and =system send it to libdeflate and to libz. The
    // bytes differ, the rays do not, and this process reads all three with the
    // system's zlib.
    std::string common = " ";
    common += quote(kBox);
    common += " --width 40 --height 30 --spp 4 --quiet";
    ASSERT_EQ(run_shell(m_dir, trace_exe() + common + " --deep igzip.deep.exr").status,
              0);
    for (const char* route : {"libdeflate", "system"})
        ASSERT_EQ(run_shell(m_dir, std::string("PIXENT_ZLIB=") + route + " " +
                                       trace_exe() + common + " --deep " + route +
                                       ".deep.exr")
                      .status,
                  0)
            << route;
    const auto igzip = pixent::test::read_text(m_dir / "igzip.deep.exr");
    const auto libdeflate = pixent::test::read_text(m_dir / "libdeflate.deep.exr");
    const auto system = pixent::test::read_text(m_dir / "system.deep.exr");
    EXPECT_FALSE(igzip == libdeflate);
    EXPECT_FALSE(igzip == system);
    EXPECT_FALSE(libdeflate == system);
    const auto rays = deep_samples((m_dir / "igzip.deep.exr").string());
    EXPECT_FALSE(rays.empty());
    EXPECT_TRUE(rays == deep_samples((m_dir / "libdeflate.deep.exr").string()))
        << "rays differ";
    EXPECT_TRUE(rays == deep_samples((m_dir / "system.deep.exr").string()))
        << "rays differ";
}

TEST_F(CliTest, SceneWithoutLightsWarnsAndUsesAWhiteBackground) {
    pixent::test::Fixture fx;
    pixent::test::FixtureMaterial m;
    m.base = {0.5f, 0.5f, 0.5f};
    fx.materials.push_back(m);
    fx.meshes.push_back(pixent::test::quad_z(10, 1, true, 0)); // behind the camera
    pixent::test::write_gltf(m_dir, "bare", fx);
    const auto r =
        run_shell(m_dir, trace_exe() + " bare.gltf -o bare.exr --width 4 --spp 1");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
    OIIO::ImageBuf img((m_dir / "bare.exr").string());
    ASSERT_TRUE(img.read());
    float px[3];
    img.getpixel(1, 2, px, 3);
    EXPECT_EQ(px[0], 1.0f);
    EXPECT_EQ(px[1], 1.0f);
    EXPECT_EQ(px[2], 1.0f);
}

} // namespace
