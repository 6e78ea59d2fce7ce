// The programs start without OIIO's libraries: neither is a dependency of pixent-trace,
// pixent-render or pixent-sample, a render to OpenEXR never loads them, and a picture
// format loads OIIO through the images module, whose absence is one line and no file
// (docs/architecture.md, "The images module").
#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <OpenImageIO/imagebuf.h>

#include <gtest/gtest.h>

#include <cmath>

namespace {

namespace fs = std::filesystem;
using pixent::test::quote;
using pixent::test::run_shell;

const std::string kBox =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

// The shared libraries a program's ELF header names (DT_NEEDED), through readelf
std::vector<std::string> needed(const std::string& program) {
    const auto r = run_shell("readelf -d " + quote(program));
    EXPECT_EQ(r.status, 0) << r.err;
    std::vector<std::string> names;
    for (const std::string& line : pixent::test::lines(r.out)) {
        const size_t open = line.find("(NEEDED)");
        const size_t at = line.find('[');
        if (open != std::string::npos && at != std::string::npos)
            names.push_back(line.substr(at + 1, line.find(']') - at - 1));
    }
    return names;
}

// Whether the dynamic loader's log (LD_DEBUG=files) of a run shows it loading OIIO's
// image library, as a dependency or by dlopen
bool loads_image_library(const std::string& log) {
    return log.find("file=libOpenImageIO.so") != std::string::npos;
}

TEST(ProgramStart, NeitherProgramNeedsTheImageLibrary) {
    for (const std::string program : {PIXENT_TRACE_EXE, PIXENT_RENDER_EXE}) {
        const std::vector<std::string> libs = needed(program);
        ASSERT_FALSE(libs.empty()) << program;
        for (const std::string& lib : libs)
            EXPECT_NE(lib.rfind("libOpenImageIO.so", 0), 0u) << program << ": " << lib;
    }
}

// OIIO's utility library builds its string table before main: the programs' command
// lines, text and paths are CLI11's and the standard library's.
TEST(ProgramStart, NoProgramNeedsTheUtilityLibrary) {
    for (const std::string program :
         {PIXENT_TRACE_EXE, PIXENT_RENDER_EXE, PIXENT_SAMPLE_EXE}) {
        const std::vector<std::string> libs = needed(program);
        ASSERT_FALSE(libs.empty()) << program;
        for (const std::string& lib : libs)
            EXPECT_NE(lib.rfind("libOpenImageIO_Util.so", 0), 0u)
                << program << ": " << lib;
    }
}

TEST(ProgramStart, AnOpenExrRenderLoadsNoImageLibrary) {
    const fs::path dir = pixent::test::scratch_dir();
    const auto r =
        run_shell(dir, "LD_DEBUG=files " + quote(PIXENT_TRACE_EXE) + " " + quote(kBox) +
                           " --width 1 --height 1 -o x.exr --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir / "x.exr"));
    // The log does show the libraries that are loaded
    EXPECT_NE(r.err.find("file=libOpenEXR"), std::string::npos) << r.err;
    EXPECT_FALSE(loads_image_library(r.err));
    EXPECT_EQ(r.err.find("file=libOpenImageIO_Util.so"), std::string::npos);
}

// A PNG goes through the images module: OIIO's image library is loaded then, and the
// picture holds the EXR's colour in sRGB bytes with its alpha.
TEST(ProgramStart, APngIsWrittenThroughTheImagesModule) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string args = quote(kBox) + " --width 6 --height 4 --spp 2 --quiet";
    const auto png = run_shell(dir, "LD_DEBUG=files " + quote(PIXENT_TRACE_EXE) + " " +
                                        args + " -o x.png");
    ASSERT_EQ(png.status, 0) << png.err;
    EXPECT_TRUE(loads_image_library(png.err));
    ASSERT_EQ(run_shell(dir, quote(PIXENT_TRACE_EXE) + " " + args + " -o x.exr").status,
              0);
    OIIO::ImageBuf picture((dir / "x.png").string()), flat((dir / "x.exr").string());
    ASSERT_TRUE(picture.read()) << picture.geterror();
    ASSERT_TRUE(flat.read()) << flat.geterror();
    ASSERT_EQ(picture.spec().width, 6);
    ASSERT_EQ(picture.spec().height, 4);
    ASSERT_EQ(picture.nchannels(), 4); // PNG holds alpha: RGBA
    EXPECT_EQ(picture.spec().format, OIIO::TypeDesc::UINT8);
    const auto srgb = [](float c) {
        c = std::clamp(c, 0.0f, 1.0f);
        return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f;
    };
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 6; ++x) {
            // One 8-bit step, the rounding of the bytes
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(picture.getchannel(x, y, 0, c),
                            srgb(flat.getchannel(x, y, 0, c)), 1.0 / 255)
                    << x << "," << y << " channel " << c;
            EXPECT_NEAR(picture.getchannel(x, y, 0, 3), flat.getchannel(x, y, 0, 3),
                        1.0 / 255);
        }
}

// A copy of the program with no lib/pixent beside its bin/: no images module
fs::path program_without_module(const fs::path& dir, const std::string& program) {
    fs::create_directories(dir / "bin");
    const fs::path copy = dir / "bin" / fs::path(program).filename();
    fs::copy_file(program, copy);
    return copy;
}

TEST(ProgramStart, AMissingModuleIsOneLineAndNoFile) {
    const fs::path dir = pixent::test::scratch_dir();
    const fs::path trace = program_without_module(dir, PIXENT_TRACE_EXE);
    const std::string module =
        (dir / "lib" / "pixent" / "pixent_images.so").lexically_normal().string();
    const auto r = run_shell(dir, quote(trace.string()) + " " + quote(kBox) +
                                      " --width 2 --height 2 -o x.png --quiet");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err, "pixent-trace: x.png: cannot write it: " + module +
                         ": no such file (pixent's image module)\n");
    EXPECT_FALSE(fs::exists(dir / "x.png"));
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_TRUE(e.path().filename() == "bin") << e.path();
    // OpenEXR needs no module
    const auto exr = run_shell(dir, quote(trace.string()) + " " + quote(kBox) +
                                        " --width 2 --height 2 -o x.exr --quiet");
    EXPECT_EQ(exr.status, 0) << exr.err;
    EXPECT_TRUE(fs::exists(dir / "x.exr"));

    // pixent-render draws PNG pictures in every run: it stops before making its folder
    const fs::path render = program_without_module(dir, PIXENT_RENDER_EXE);
    const auto run = run_shell(dir, quote(render.string()) + " " + quote(kBox) +
                                        " --width 8 -o out --quiet");
    EXPECT_EQ(run.status, 1);
    EXPECT_EQ(run.err,
              "pixent-render: " + module + ": no such file (pixent's image module)\n");
    EXPECT_FALSE(fs::exists(dir / "out"));
}

} // namespace
