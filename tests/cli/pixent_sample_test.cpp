// pixent-sample as a user runs it: the real binary through the shell, its exit status,
// its stderr, and the files it leaves behind (docs/file-formats.md sections 1, 4 and 5).
#include "sampler/maps.h"
#include "tests/support/deep_fixture.h"
#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace pixent {
namespace {

namespace fs = std::filesystem;
using test::FixtureImage;
using test::FixtureOptions;

const std::string kProgram = PIXENT_TEST_PIXENT_SAMPLE;
const std::string kDeepData = std::string(PIXENT_TEST_DATA_DIR) + "/deep";
const std::string kBadExr = PIXENT_TEST_BAD_EXR_DIR;

using test::lines;
using test::quote;
using test::read_text;
using test::RunResult;

// Runs `pixent-sample ARGS` in `dir` through the shell, after `prefix` (e.g. a ulimit).
RunResult run(const fs::path& dir, const std::string& args,
              const std::string& prefix = "", const std::string& program = kProgram) {
    test::RunOptions options;
    options.dir = dir;
    return test::run_shell(prefix + (prefix.empty() ? "" : "; ") + "exec " +
                               quote(program) + " " + args,
                           options);
}

// The names in a folder, hidden ones (the temporary outputs) included.
std::set<std::string> listing(const fs::path& dir) {
    std::set<std::string> names;
    if (fs::exists(dir))
        for (const auto& e : fs::directory_iterator(dir))
            names.insert(e.path().filename().string());
    return names;
}

std::string describe(const std::set<std::string>& names) {
    std::string s;
    for (const auto& n : names)
        s += n + " ";
    return s;
}

// A deep file in the contract's layout with random rays, 0..64 a pixel.
std::string write_fixture(const fs::path& dir, const std::string& name,
                          const Imath::Box2i& window = {{-3, 5}, {20, 21}},
                          int max_count = 64, FixtureOptions fo = {}) {
    fo.data_window = window;
    const FixtureImage image = test::random_image(window, 4242, max_count);
    const std::string path = (dir / name).string();
    test::write_deep_fixture(path, fo, image.source());
    return path;
}

struct Image {
    OIIO::ImageSpec spec;
    std::vector<float> pixels;
    float at(size_t p, const std::string& channel) const {
        const int c = spec.channelindex(channel);
        EXPECT_GE(c, 0) << channel;
        return c < 0 ? NAN : pixels[p * spec.nchannels + c];
    }
};

Image read_image(const fs::path& path) {
    Image image;
    auto in = OIIO::ImageInput::open(path.string());
    EXPECT_TRUE(in) << OIIO::geterror();
    if (!in)
        return image;
    image.spec = in->spec();
    image.pixels.resize(image.spec.image_pixels() * image.spec.nchannels);
    EXPECT_TRUE(in->read_image(0, 0, 0, image.spec.nchannels, OIIO::TypeDesc::FLOAT,
                               image.pixels.data()))
        << in->geterror();
    return image;
}

// A failed run: the status, exactly one line on stderr that starts with the program's
// name and names `subject`, and nothing left in the output folder.
void expect_clean_failure(const RunResult& r, int status, const std::string& subject,
                          const fs::path& out_dir,
                          const std::set<std::string>& allowed = {}) {
    EXPECT_EQ(r.status, status) << r.err;
    const std::vector<std::string> err = lines(r.err);
    ASSERT_EQ(err.size(), 1u) << "stderr:\n" << r.err;
    EXPECT_EQ(err[0].rfind("pixent-sample: ", 0), 0u) << err[0];
    EXPECT_NE(err[0].find(subject), std::string::npos) << err[0];
    EXPECT_EQ(err[0].find("bad_alloc"), std::string::npos) << err[0];
    EXPECT_EQ(listing(out_dir), allowed) << describe(listing(out_dir));
}

// The outputs every failing run below asks for.
const std::string kOutputs = "--maps out/maps.exr -o out/spp.exr --png out/png --quiet";

TEST(PixentSample, HelpAndVersion) {
    const fs::path dir = test::scratch_dir();
    const RunResult help = run(dir, "--help");
    EXPECT_EQ(help.status, 0);
    EXPECT_EQ(help.out.rfind("Usage:", 0), 0u) << help.out;
    EXPECT_NE(help.out.find("Example"), std::string::npos);
    EXPECT_NE(help.out.find("pixent-sample pass1.deep.exr"), std::string::npos);
    EXPECT_TRUE(help.err.empty()) << help.err;
    const RunResult version = run(dir, "--version");
    EXPECT_EQ(version.status, 0);
    EXPECT_EQ(version.out, "pixent-sample " PIXENT_VERSION "\n");
}

TEST(PixentSample, UsageErrorsExitWithTwoAndOneLine) {
    const fs::path dir = test::scratch_dir();
    const std::string deep = write_fixture(dir, "in.exr");
    fs::create_directories(dir / "out");
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"", "no deep file"},
        {"in.exr in.exr", "one deep file"},
        {"in.exr --criterion sharpness", "sharpness"},
        {"in.exr --budget -1", "--budget"},
        {"in.exr --budget lots", "--budget"},
        {"in.exr --max-spp 0", "--max-spp"},
        {"in.exr --delta 1.5", "--delta"},
        {"in.exr --blend CB+Cx", "--blend"},
        {"in.exr --weights 1,2", "--weights"},
        {"in.exr --threads -2", "--threads"},
        {"in.exr --frobnicate", "--frobnicate"},
        {"in.exr --maps out/same.exr -o out/same.exr", "same file"},
    };
    for (const auto& [args, subject] : cases) {
        SCOPED_TRACE(args);
        const RunResult r = run(dir, args + " " +
                                         (args.find("--maps") == std::string::npos
                                              ? kOutputs
                                              : std::string("--quiet")));
        expect_clean_failure(r, 2, subject, dir / "out");
    }
}

// A mistyped or out-of-range number: the one line names the flag and the value, in
// the words every pixent program uses (docs/file-formats.md section 1).
TEST(PixentSample, BadNumbersNameTheFlagAndTheValue) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    fs::create_directories(dir / "out");
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"--budget abc", "--budget: 'abc' is not a non-negative number"},
        {"--budget=-1", "--budget: '-1' is not a non-negative number"},
        {"--budget 3x", "--budget: '3x' is not a non-negative number"},
        {"--max-spp 0", "--max-spp: '0' is not a positive integer"},
        {"--max-spp 2.5", "--max-spp: '2.5' is not a positive integer"},
        {"--max-spp 64x", "--max-spp: '64x' is not a positive integer"},
        {"--max-spp -5", "--max-spp: '-5' is not a positive integer"},
        {"--delta 1.5", "--delta: '1.5' is not a number in [0, 1]"},
        {"--delta=abc", "--delta: 'abc' is not a number in [0, 1]"},
        {"--threads -1", "--threads: '-1' is not a non-negative integer"},
        {"--threads 2.5", "--threads: '2.5' is not a non-negative integer"},
        {"--max-memory 3Q", "--max-memory: '3Q' is not a size"},
    };
    for (const auto& [args, message] : cases) {
        SCOPED_TRACE(args);
        const RunResult r = run(dir, "in.exr " + args + " " + kOutputs);
        expect_clean_failure(r, 2, "pixent-sample: " + message, dir / "out");
    }
}

TEST(PixentSample, EqualsSignAndShortHelp) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    const RunResult h = run(dir, "-h");
    EXPECT_EQ(h.status, 0);
    EXPECT_EQ(h.out, run(dir, "--help").out);
    const RunResult spaced =
        run(dir, "in.exr -o spaced.exr --budget 4 --max-spp 16 --quiet");
    ASSERT_EQ(spaced.status, 0) << spaced.err;
    const RunResult joined =
        run(dir, "in.exr -o joined.exr --budget=4 --max-spp=16 --quiet");
    ASSERT_EQ(joined.status, 0) << joined.err;
    EXPECT_EQ(read_image(dir / "joined.exr").pixels,
              read_image(dir / "spaced.exr").pixels);
    // Which the default budget would not give.
    ASSERT_EQ(run(dir, "in.exr -o default.exr --quiet").status, 0);
    EXPECT_NE(read_image(dir / "default.exr").pixels,
              read_image(dir / "spaced.exr").pixels);
}

TEST(PixentSample, FileErrorsExitWithOneLineNamingTheFile) {
    const fs::path dir = test::scratch_dir();
    fs::create_directories(dir / "out");
    test::write_flat_exr((dir / "flat.exr").string(), 8, 4);
    std::ofstream(dir / "text.exr") << "This is not an OpenEXR file.\n";
    fs::create_directories(dir / "folder.exr");
    // A valid deep file cut short in its pixel data, and one cut inside its header.
    const std::string deep = write_fixture(dir, "whole.exr");
    const std::string bytes = read_text(deep);
    std::ofstream(dir / "truncated.exr", std::ios::binary)
        << bytes.substr(0, bytes.size() / 2);
    std::ofstream(dir / "header-only.exr", std::ios::binary) << bytes.substr(0, 40);
    fs::copy_file(kDeepData + "/oiio/oiiotool-deep_deep-nosamples.exr",
                  dir / "nosamples.exr");
    fs::copy_file(kDeepData + "/oiio/oiiotool-deep_deep-onesample.exr",
                  dir / "onesample.exr");
    for (const char* name :
         {"missing.exr", "flat.exr", "text.exr", "folder.exr", "truncated.exr",
          "header-only.exr", "nosamples.exr", "onesample.exr"}) {
        SCOPED_TRACE(name);
        const RunResult r = run(dir, std::string(name) + " " + kOutputs);
        expect_clean_failure(r, 1, std::string("pixent-sample: ") + name + ": ",
                             dir / "out");
    }
}

// Every corrupt or truncated file of tests/data/bad-exr (openexr's test images and
// OpenImageIO's testsuite). bomb.exr claims 12 GB: under a 1 GiB address-space limit it
// must still fail with its one line, not with an allocation failure or a signal.
TEST(PixentSample, CorruptFilesFailCleanly) {
    const fs::path dir = test::scratch_dir();
    fs::create_directories(dir / "out");
    int files = 0;
    for (const auto& e : fs::directory_iterator(kBadExr)) {
        if (e.path().extension() != ".exr")
            continue;
        ++files;
        const std::string path = e.path().string();
        SCOPED_TRACE(path);
        const RunResult r = run(dir, quote(path) + " " + kOutputs, "ulimit -v 1048576");
        expect_clean_failure(r, 1, "pixent-sample: " + path + ": ", dir / "out");
    }
    EXPECT_EQ(files, 10);
}

// A deep file of our own whose header is patched to claim a data window of 200000 x
// 200000 pixels (the per-pixel tables alone would need 320 GB): refused in one line,
// under a 1 GiB address-space limit, without trying to allocate.
TEST(PixentSample, HeaderClaimingAHugeWindowIsRefusedWithoutAllocating) {
    const fs::path dir = test::scratch_dir();
    fs::create_directories(dir / "out");
    std::string bytes = read_text(write_fixture(dir, "small.exr"));
    const std::string key("dataWindow\0box2i\0", 17);
    const size_t at = bytes.find(key);
    ASSERT_NE(at, std::string::npos);
    // Then the size (16) and xMin, yMin, xMax, yMax as little-endian int32.
    for (size_t field : {2, 3}) {
        const uint32_t v = 199999;
        for (size_t i = 0; i < 4; ++i)
            bytes[at + key.size() + 4 + field * 4 + i] = char((v >> (8 * i)) & 0xff);
    }
    std::ofstream(dir / "huge.exr", std::ios::binary) << bytes;
    const RunResult r = run(dir, "huge.exr " + kOutputs, "ulimit -v 1048576");
    expect_clean_failure(r, 1, "pixent-sample: huge.exr: ", dir / "out");
    // The limit itself: 24 x 17 pixels need 3264 bytes of tables, more than 2K.
    const RunResult limited = run(dir, "small.exr --max-memory 2K " + kOutputs);
    expect_clean_failure(limited, 1, "pixent-sample: small.exr: ", dir / "out");
    EXPECT_NE(limited.err.find("memory"), std::string::npos) << limited.err;
}

// A failure after some outputs are complete takes those back too.
TEST(PixentSample, FailureWhileWritingRemovesTheOutputsAlreadyWritten) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    fs::create_directories(dir / "out");
    std::ofstream(dir / "out" / "file") << "a file where the PNG folder should go\n";
    const RunResult png =
        run(dir, "in.exr --maps out/maps.exr -o out/spp.exr --png out/file --quiet");
    expect_clean_failure(png, 1, "out/file", dir / "out", {"file"});
    const RunResult spp =
        run(dir, "in.exr --maps out/maps.exr -o out/missing/spp.exr --quiet");
    expect_clean_failure(spp, 1, "out/missing/spp.exr", dir / "out", {"file"});
    // The maps file's commit fails (a folder holds its name) while the sample-count
    // file waits, whole, at its temporary name: that goes too.
    fs::create_directories(dir / "out" / "folder.exr");
    const RunResult maps =
        run(dir, "in.exr --maps out/folder.exr -o out/spp.exr --quiet");
    expect_clean_failure(maps, 1, "out/folder.exr", dir / "out", {"file", "folder.exr"});
}

TEST(PixentSample, NeverWritesOverItsInput) {
    const fs::path dir = test::scratch_dir();
    const std::string deep = write_fixture(dir, "in.exr");
    fs::create_symlink("in.exr", dir / "link.exr");
    fs::create_directories(dir / "sub");
    const std::string before = read_text(deep);
    for (const char* args :
         {"in.exr --maps in.exr", "in.exr -o in.exr", "in.exr --maps link.exr",
          "in.exr -o link.exr", "in.exr --maps sub/../in.exr", "link.exr -o in.exr"}) {
        SCOPED_TRACE(args);
        const RunResult r = run(dir, std::string(args) + " --quiet");
        expect_clean_failure(r, 1, "in.exr", dir, {"in.exr", "link.exr", "sub"});
        EXPECT_TRUE(fs::is_symlink(dir / "link.exr"));
        EXPECT_EQ(read_text(deep), before);
    }
}

// The real deep files: colour maps made, and each fallback warned about once.
TEST(PixentSample, RealDeepFilesWarnOnceAndMakeTheColourMaps) {
    const fs::path dir = test::scratch_dir();
    for (const char* name :
         {"LowResLeftView_Balls.exr", "openexr/11.deep.exr", "openexr/42.deep.exr"}) {
        SCOPED_TRACE(name);
        const std::string path = kDeepData + "/" + name;
        fs::remove_all(dir / "out");
        fs::create_directories(dir / "out");
        const RunResult r =
            run(dir, quote(path) + " --maps out/maps.exr -o out/spp.exr --quiet");
        EXPECT_EQ(r.status, 0) << r.err;
        const std::vector<std::string> err = lines(r.err);
        ASSERT_EQ(err.size(), 2u) << r.err;
        EXPECT_EQ(err[0], "pixent-sample: " + path +
                              ": warning: no distance channel: distances taken from Z");
        EXPECT_EQ(err[1], "pixent-sample: " + path +
                              ": warning: no cos channel: geometric maps skipped");
        EXPECT_EQ(listing(dir / "out"), (std::set<std::string>{"maps.exr", "spp.exr"}));

        const Image maps = read_image(dir / "out" / "maps.exr");
        ASSERT_EQ(maps.spec.nchannels, kMapChannelCount);
        EXPECT_EQ(maps.spec.get_int_attribute("pixent:geometric", -1), 0);
        double colour = 0, contrast = 0, spp = 0;
        for (size_t p = 0; p < size_t(maps.spec.image_pixels()); ++p) {
            colour += maps.at(p, "R") + maps.at(p, "G") + maps.at(p, "B");
            contrast += maps.at(p, "CB");
            spp += maps.at(p, "spp");
            ASSERT_EQ(maps.at(p, "CgB"), 0.f);
        }
        EXPECT_GT(colour, 0);
        EXPECT_GT(spp, 0);
        EXPECT_GT(contrast, 0);
    }
}

// The sample-count map of docs/file-formats.md section 5, checked against the maps file's
// own criterion channel: E = round(B·P) extra rays in all, each pixel's extra count
// within one ray of its share E·m_i/Σm (where no cap binds), and k_i <= target <=
// max-spp.
void expect_allocation(const Image& maps, const Image& spp, const std::string& criterion,
                       double budget, uint32_t max_spp) {
    ASSERT_EQ(spp.spec.nchannels, 1);
    ASSERT_EQ(spp.spec.channelnames[0], "spp");
    ASSERT_EQ(spp.spec.x, maps.spec.x);
    ASSERT_EQ(spp.spec.y, maps.spec.y);
    ASSERT_EQ(spp.spec.image_pixels(), maps.spec.image_pixels());
    const size_t P = size_t(maps.spec.image_pixels());
    const uint64_t E = uint64_t(std::llround(budget * double(P)));
    double total = 0;
    for (size_t p = 0; p < P; ++p)
        total += std::max(0.f, maps.at(p, criterion));
    uint64_t given = 0;
    bool capped = false;
    for (size_t p = 0; p < P; ++p) {
        const float target = spp.pixels[p];
        const float k = maps.at(p, "spp");
        ASSERT_EQ(target, std::floor(target));
        ASSERT_GE(target, k);
        ASSERT_LE(target, float(max_spp));
        capped = capped || target == float(max_spp);
        given += uint64_t(target - k);
    }
    EXPECT_EQ(given, E);
    if (capped)
        return;
    for (size_t p = 0; p < P; ++p) {
        const double m = std::max(0.f, maps.at(p, criterion));
        const double share = total > 0 ? double(E) * m / total : double(E) / double(P);
        const double extra = spp.pixels[p] - maps.at(p, "spp");
        ASSERT_LT(std::abs(extra - share), 1.0) << "pixel " << p << " " << criterion;
    }
}

class CriterionTest : public ::testing::TestWithParam<const char*> {};

TEST_P(CriterionTest, SampleCountMapSharesTheBudgetByTheCriterion) {
    const fs::path dir = test::scratch_dir();
    const std::string deep = write_fixture(dir, "in.exr");
    const std::string criterion = GetParam();
    const RunResult r =
        run(dir, "in.exr --maps maps.exr -o spp.exr --quiet --criterion " + criterion);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    const Image maps = read_image(dir / "maps.exr");
    const Image spp = read_image(dir / "spp.exr");
    EXPECT_EQ(spp.spec.get_string_attribute("pixent:criterion"), criterion);
    expect_allocation(maps, spp, criterion, 24, 1024);
}

INSTANTIATE_TEST_SUITE_P(Criteria, CriterionTest,
                         ::testing::Values("blend", "C.R", "CB.G", "C", "CB", "CgB",
                                           "CgL", "Q", "p", "pd", "mitchell", "var"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                             std::string name = info.param;
                             std::replace(name.begin(), name.end(), '.', '_');
                             return name;
                         });

TEST(PixentSample, BudgetAndCapAreHonoured) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    // Most pixels of the fixture hold 64 rays or fewer; a cap of 70 binds for many.
    const RunResult r = run(dir, "in.exr --maps maps.exr -o spp.exr --quiet --budget 2.5 "
                                 "--max-spp 70 --criterion CB");
    ASSERT_EQ(r.status, 0) << r.err;
    const Image maps = read_image(dir / "maps.exr");
    const Image spp = read_image(dir / "spp.exr");
    expect_allocation(maps, spp, "CB", 2.5, 70);
}

// Without --maps the maps are still those of the file, and the default run's summary
// goes to stdout, with nothing on stderr when it is not a terminal.
TEST(PixentSample, DefaultRunPrintsASummaryAndNoProgressBarOffATerminal) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    const RunResult r = run(dir, "in.exr -o spp.exr");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_EQ(r.out.rfind("pixent-sample: in.exr\n", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("HT (eq. 5)"), std::string::npos) << r.out;
    EXPECT_EQ(listing(dir), (std::set<std::string>{"in.exr", "spp.exr"}));
    // The summary ends with the files written, one line each
    const std::string wrote = "\nwrote spp.exr\n";
    EXPECT_EQ(r.out.substr(r.out.size() - std::min(r.out.size(), wrote.size())), wrote)
        << r.out;
    const RunResult m = run(dir, "in.exr --maps m.exr -o s.exr --png pics");
    ASSERT_EQ(m.status, 0) << m.err;
    EXPECT_NE(m.out.find("\nwrote m.exr\nwrote s.exr\nwrote pics/"), std::string::npos)
        << m.out;
    EXPECT_NE(m.out.find("\nwrote pics/image.png\n"), std::string::npos) << m.out;
}

// The maps file pixent-sample writes through its spool holds, pixel for pixel, what the
// library computes in memory (docs/file-formats.md section 4; the plugin presents the
// latter).
TEST(PixentSample, MapsFileEqualsTheLibrarysMaps) {
    const fs::path dir = test::scratch_dir();
    // Taller than one 64-row block of the writer and wider than one chunk's pixels.
    const std::string deep = write_fixture(dir, "in.exr", {{-3, 5}, {699, 204}}, 6);
    const RunResult r = run(dir, "in.exr --maps maps.exr --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const Image file = read_image(dir / "maps.exr");
    auto maps = compute_maps(deep, MapsOptions());
    ASSERT_TRUE(maps) << maps.error();
    const size_t P = size_t(file.spec.image_pixels());
    ASSERT_EQ(maps->pixels.size(), P * kMapChannelCount);
    int mismatches = 0;
    for (size_t p = 0; p < P; ++p)
        for (int c = 0; c < kMapChannelCount; ++c) {
            const float want = maps->pixels[p * kMapChannelCount + c];
            const float got = file.at(p, map_channel_names()[c]);
            if (!(got == want) && ++mismatches <= 10)
                ADD_FAILURE() << "pixel " << p << " " << map_channel_names()[c] << ": "
                              << got << " instead of " << want;
        }
    EXPECT_EQ(mismatches, 0);
}

// Same input, one thread or two: the same bytes (the outputs carry no DateTime).
TEST(PixentSample, OutputDoesNotDependOnTheThreadCount) {
    const fs::path dir = test::scratch_dir();
    // Several chunks of 65536 pixels, so the pipeline runs chunks side by side.
    write_fixture(dir, "in.exr", {{0, 0}, {255, 599}}, 12);
    for (const char* threads : {"1", "2"}) {
        const std::string t(threads);
        const RunResult r =
            run(dir, "in.exr --maps maps" + t + ".exr -o spp" + t + ".exr --png png" + t +
                         " --quiet --threads " + t);
        ASSERT_EQ(r.status, 0) << r.err;
    }
    // EXPECT_TRUE, not EXPECT_EQ: gtest would diff megabytes of binary text.
    for (const char* name : {"maps", "spp"}) {
        const std::string one = read_text(dir / (name + std::string("1.exr")));
        const std::string two = read_text(dir / (name + std::string("2.exr")));
        EXPECT_GT(one.size(), 1000u);
        EXPECT_TRUE(one == two) << name;
    }
    int pngs = 0;
    for (const auto& e : fs::directory_iterator(dir / "png1")) {
        ++pngs;
        EXPECT_TRUE(read_text(e.path()) == read_text(dir / "png2" / e.path().filename()))
            << e.path().filename();
    }
    // the 13 of the paper's maps, the default criterion's terms (sigma3.png,
    // relsigma3.png and dispsigma3.png) and their weighted sum, criterion.png
    EXPECT_EQ(pngs, 17);
}

TEST(PixentSample, PngFolderHoldsTheDocumentedPictures) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    const RunResult r = run(dir, "in.exr --png png --quiet --criterion CB.R");
    ASSERT_EQ(r.status, 0) << r.err;
    const std::set<std::string> expected = {
        "image.png", "spp.png", "Q.png",  "C.png",   "CB.png",  "p.png",  "blend.png",
        "var.png",   "Qg.png",  "Cg.png", "CgB.png", "CgL.png", "pd.png", "CB.R.png"};
    EXPECT_EQ(listing(dir / "png"), expected) << describe(listing(dir / "png"));
    for (const std::string& name : expected) {
        SCOPED_TRACE(name);
        const Image png = read_image(dir / "png" / name);
        EXPECT_EQ(png.spec.nchannels, 3);
        // The maps get their legend below them (48 rows, docs/file-formats.md, "PNG
        // pictures") on a canvas as wide as its text; the flattened image none.
        const bool map = name != "image.png";
        EXPECT_EQ(png.spec.width > 24, map);
        EXPECT_EQ(png.spec.height, map ? 17 + 48 : 17);
        EXPECT_EQ(png.spec.format, OIIO::TypeDesc::UINT8);
    }
    // The sample-count picture runs blue to red from the fewest rays to the most.
    const Image spp = read_image(dir / "png" / "spp.png");
    float reddest = 0, bluest = 0;
    for (int y = 0; y < 17; ++y)
        for (int x = 0; x < 24; ++x) {
            const size_t p = size_t(y) * spp.spec.width + x;
            reddest = std::max(reddest, spp.pixels[p * 3] - spp.pixels[p * 3 + 2]);
            bluest = std::max(bluest, spp.pixels[p * 3 + 2] - spp.pixels[p * 3]);
        }
    EXPECT_GT(reddest, 0.5f);
    EXPECT_GT(bluest, 0.5f);
}

// A criterion that mixes maps gets a picture of the sum that shared the rays out,
// criterion.png, beside its terms' maps; a criterion of one map is its map already.
TEST(PixentSample, PngFolderHoldsTheMixedCriterionsPicture) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    RunResult r = run(dir, "in.exr --png mixed --quiet --criterion 0.25*CB.R+0.75*var");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(listing(dir / "mixed").count("criterion.png"))
        << describe(listing(dir / "mixed"));
    EXPECT_TRUE(listing(dir / "mixed").count("CB.R.png"));
    const Image png = read_image(dir / "mixed" / "criterion.png");
    EXPECT_EQ(png.spec.nchannels, 3);
    EXPECT_EQ(png.spec.height, 17 + 48); // the map and its legend
    const fs::path single = test::scratch_dir();
    write_fixture(single, "in.exr");
    r = run(single, "in.exr --png single --quiet --criterion CB.R");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_FALSE(listing(single / "single").count("criterion.png"))
        << describe(listing(single / "single"));
}

TEST(PixentSample, PngFolderOfAFileWithoutCosHasNoGeometricPictures) {
    const fs::path dir = test::scratch_dir();
    const RunResult r =
        run(dir, quote(kDeepData + "/LowResLeftView_Balls.exr") + " --png png --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const std::set<std::string> expected = {
        "image.png",     "spp.png",        "Q.png",        "C.png",  "CB.png",
        "p.png",         "blend.png",      "var.png",      "pd.png", "sigma3.png",
        "relsigma3.png", "dispsigma3.png", "criterion.png"};
    EXPECT_EQ(listing(dir / "png"), expected) << describe(listing(dir / "png"));
    const Image image = read_image(dir / "png" / "image.png");
    EXPECT_EQ(image.spec.nchannels, 3);
    EXPECT_EQ(image.spec.width, 764);
    EXPECT_EQ(image.spec.height, 406);
}

// The summary's criterion line gives the minimum, mean and maximum of the criterion's
// map, here worked out from the maps file.
TEST(PixentSample, SummaryGivesTheCriterionsMinimumMeanAndMaximum) {
    const fs::path dir = test::scratch_dir();
    write_fixture(dir, "in.exr");
    const RunResult r = run(dir, "in.exr --criterion CB --maps maps.exr");
    ASSERT_EQ(r.status, 0) << r.err;
    const Image maps = read_image(dir / "maps.exr");
    const size_t pixels = size_t(maps.spec.image_pixels());
    ASSERT_GT(pixels, 0u);
    double lo = INFINITY, hi = -INFINITY, sum = 0;
    for (size_t p = 0; p < pixels; ++p) {
        const double v = maps.at(p, "CB");
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        sum += v;
    }
    ASSERT_LT(lo, hi); // a map that varies, so that the three numbers differ
    double min = NAN, mean = NAN, max = NAN;
    const size_t at = r.out.find("  criterion   CB: ");
    ASSERT_NE(at, std::string::npos) << r.out;
    ASSERT_EQ(std::sscanf(r.out.c_str() + at,
                          "  criterion   CB: min %lf, mean %lf, max %lf", &min, &mean,
                          &max),
              3)
        << r.out;
    // Printed with 6 significant digits.
    EXPECT_NEAR(min, lo, 1e-5 * std::abs(lo) + 1e-12);
    EXPECT_NEAR(mean, sum / double(pixels), 1e-5 * std::abs(sum / double(pixels)));
    EXPECT_NEAR(max, hi, 1e-5 * std::abs(hi));
}

// The image module (heat maps, statistics) missing from beside the program: --png
// fails in one line naming it and leaves nothing; a run without --png writes its
// files and leaves out only the criterion's statistics, with a warning.
TEST(PixentSample, MissingImageModuleCostsOnlyWhatNeedsIt) {
    const fs::path dir = test::scratch_dir();
    fs::create_directories(dir / "bin");
    fs::copy_file(kProgram, dir / "bin" / "pixent-sample");
    const std::string program = (dir / "bin" / "pixent-sample").string();
    write_fixture(dir, "in.exr");
    fs::create_directories(dir / "out");

    const RunResult png = run(dir, "in.exr -o out/spp.exr --png out/png", "", program);
    expect_clean_failure(png, 1, "pixent_images.so", dir / "out");

    const RunResult plain = run(dir, "in.exr -o out/spp.exr", "", program);
    EXPECT_EQ(plain.status, 0) << plain.err;
    const std::vector<std::string> err = lines(plain.err);
    ASSERT_EQ(err.size(), 1u) << plain.err;
    EXPECT_EQ(err[0].rfind("pixent-sample: warning: ", 0), 0u) << err[0];
    EXPECT_NE(err[0].find("pixent_images.so"), std::string::npos) << err[0];
    EXPECT_NE(plain.out.find("HT (eq. 5)"), std::string::npos) << plain.out;
    EXPECT_EQ(plain.out.find("criterion"), std::string::npos) << plain.out;
    EXPECT_EQ(listing(dir / "out"), (std::set<std::string>{"spp.exr"}));
}

// A two-view deep file: without --part one line lists the parts and part 0 is read;
// --part picks a part by number or name, and a part that is not there is one line that
// lists them. The maps file carries the part's view and the source's owner and comments.
TEST(PixentSample, MultipartFilesListTheirPartsAndReadTheOneAskedFor) {
    const fs::path dir = test::scratch_dir();
    test::write_two_view_fixture((dir / "views.exr").string());
    const std::string parts =
        "2 parts: 0 'left' (view left, deep), 1 'right' (view right, deep)";
    const RunResult plain = run(dir, "views.exr --maps plain.exr --quiet");
    ASSERT_EQ(plain.status, 0) << plain.err;
    EXPECT_EQ(plain.err, "pixent-sample: warning: views.exr: " + parts +
                             "; reading part 0 (give --part N|NAME for another)\n");
    for (const char* args :
         {"--part 0 --maps left.exr", "--part=left --maps left2.exr",
          "--part 1 --maps right.exr", "--part right --maps right2.exr"}) {
        const RunResult r = run(dir, std::string("views.exr --quiet ") + args);
        ASSERT_EQ(r.status, 0) << args << ": " << r.err;
        EXPECT_TRUE(r.err.empty()) << args << ": " << r.err;
    }
    const auto pixels = [&](const char* name) {
        auto in = OIIO::ImageInput::open((dir / name).string());
        EXPECT_TRUE(in) << name;
        std::vector<float> values;
        if (!in)
            return values;
        values.resize(in->spec().image_pixels() * size_t(in->spec().nchannels));
        EXPECT_TRUE(in->read_image(0, 0, 0, -1, OIIO::TypeFloat, values.data()));
        return values;
    };
    EXPECT_EQ(pixels("plain.exr"), pixels("left.exr"));
    EXPECT_EQ(pixels("left.exr"), pixels("left2.exr"));
    EXPECT_EQ(pixels("right.exr"), pixels("right2.exr"));
    EXPECT_NE(pixels("left.exr"), pixels("right.exr"));
    Imf::InputFile right((dir / "right.exr").string().c_str());
    const auto string_of = [&](const char* name) {
        const auto* a = right.header().findTypedAttribute<Imf::StringAttribute>(name);
        return a ? a->value() : std::string("(none)");
    };
    EXPECT_EQ(string_of("view"), "right");
    EXPECT_EQ(string_of("owner"), "pixent tests");
    EXPECT_EQ(string_of("comments"), "two views");

    const RunResult missing = run(dir, "views.exr --part centre --maps c.exr");
    EXPECT_EQ(missing.status, 1);
    EXPECT_EQ(missing.err,
              "pixent-sample: --part: views.exr: no part 'centre'; " + parts + "\n");
    EXPECT_FALSE(fs::exists(dir / "c.exr"));
}

// A part is found by its view too, where its name is another (a stereo render's
// "right.deep"), and the summary names the part it measured.
TEST(PixentSample, PartIsFoundByItsViewAndNamedInTheSummary) {
    const fs::path dir = test::scratch_dir();
    FixtureOptions options;
    const FixtureImage left = test::random_image(options.data_window, 11, 6);
    const FixtureImage right = test::random_image(options.data_window, 12, 6);
    test::write_multipart_deep_fixture(
        (dir / "views.exr").string(), options,
        {{"left.deep", "left", left.source()}, {"right.deep", "right", right.source()}});
    const RunResult by_view = run(dir, "views.exr --part right --maps view.exr");
    ASSERT_EQ(by_view.status, 0) << by_view.err;
    EXPECT_NE(by_view.out.find("\n  part        1 'right.deep' (view right)\n"),
              std::string::npos)
        << by_view.out;
    ASSERT_EQ(run(dir, "views.exr --part 1 --maps number.exr --quiet").status, 0);
    EXPECT_FALSE(read_text(dir / "view.exr").empty());
    EXPECT_EQ(read_text(dir / "view.exr"), read_text(dir / "number.exr"));
}

} // namespace
} // namespace pixent
