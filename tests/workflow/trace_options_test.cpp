// The option set pixent-trace and pixent-render share (scene, camera, lights, depth and
// files), and the warning of a scene lit only by small emitters, as a user meets them.

#include "tests/support/run.h"
#include "tests/support/scratch.h"
#include "tests/tracer/gltf_fixture.h"

#include <OpenEXR/ImfDeepScanLineInputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>
#include <gtest/gtest.h>

#include <filesystem>

namespace fs = std::filesystem;
using pixent::test::quote;
using pixent::test::run_shell;

namespace {

const std::string kBox =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

// A grey floor filling the view under one emitter: a quad of side 2h at height 1,
// emitting 4 on both sides, seen from above.
std::string floor_and_emitter(const fs::path& dir, float h) {
    pixent::test::Fixture fx;
    pixent::test::FixtureMaterial grey, light;
    grey.base = {0.5f, 0.5f, 0.5f};
    light.base = {0, 0, 0};
    light.emissive = {4, 4, 4};
    light.double_sided = true;
    fx.materials = {grey, light};
    fx.meshes = {pixent::test::quad_z(0, 10, true, 0),
                 pixent::test::quad_z(1, h, true, 1)};
    fx.camera.position = {0, 0, 3};
    return pixent::test::write_gltf(dir, h < 1 ? "small" : "large", fx);
}

// The lines of `text` that contain `what`, each with its runs of spaces made one.
std::vector<std::string> lines_with(const std::string& text, const std::string& what) {
    std::vector<std::string> found;
    for (const std::string& line : pixent::test::lines(text)) {
        if (line.find(what) == std::string::npos)
            continue;
        std::string words;
        for (char c : line)
            if (c != ' ' || (!words.empty() && words.back() != ' '))
                words += c;
        found.push_back(words);
    }
    return found;
}

// The lines of a --help that describe `flag`.
std::vector<std::string> option_lines(const std::string& help, const std::string& flag) {
    std::vector<std::string> found;
    for (const std::string& line : lines_with(help, flag))
        if (line.rfind(flag + " ", 0) == 0)
            found.push_back(line);
    return found;
}

std::string trace(const std::string& args) {
    return quote(PIXENT_TRACE) + " --threads 2 " + args;
}

std::string render(const std::string& args) {
    return quote(PIXENT_RENDER) + " --threads 2 " + args;
}

} // namespace

// A scene lit only by a tiny emitter in view gets one warning naming --background, from
// both programs; a large emitter, the Cornell box and --background get none.
TEST(TraceOptions, SmallEmittersAreWarnedOfByBothPrograms) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string small = floor_and_emitter(dir, 0.05f);
    const std::string large = floor_and_emitter(dir, 3.0f);
    for (const std::string& command :
         {trace(quote(small) + " -o a.exr --width 32 --spp 1 --quiet"),
          render(quote(small) + " -o r --width 16 --spp 1 --budget 1 --quiet")}) {
        SCOPED_TRACE(command);
        const auto r = run_shell(dir, command);
        ASSERT_EQ(r.status, 0) << r.err;
        const auto warnings = lines_with(r.err, "warning");
        ASSERT_EQ(warnings.size(), 1u) << r.err;
        EXPECT_NE(warnings[0].find(small + ": lit only by emitters that cover"),
                  std::string::npos)
            << warnings[0];
        EXPECT_NE(warnings[0].find("--background"), std::string::npos) << warnings[0];
    }
    for (const std::string& command :
         {trace(quote(small) + " -o b.exr --width 32 --spp 1 --background 1,1,1"),
          trace(quote(large) + " -o c.exr --width 32 --spp 1"),
          trace(quote(kBox) + " -o d.exr --width 32 --spp 1"),
          render(quote(small) +
                 " -o r2 --width 16 --spp 1 --budget 1 --background 1,1,1")}) {
        SCOPED_TRACE(command);
        const auto r = run_shell(dir, command);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(lines_with(r.err, "warning").empty()) << r.err;
    }
}

// pixent-render takes the camera, lights, depth and file options of pixent-trace, with
// the same meaning: its pass 1 is pixent-trace's pass with the same options.
TEST(TraceOptions, RenderTakesTheSceneCameraLightAndFileOptions) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string options = " --width 12 --height 10 --spp 2 --seed 4 --camera 0 "
                                "--max-depth 2 --background 0.5,0.25,1 "
                                "--no-specular --deep-compression rle --quiet";
    ASSERT_EQ(run_shell(dir, render(quote(kBox) + " -o r --budget 2" + options)).status,
              0);
    ASSERT_EQ(run_shell(dir, trace(quote(kBox) + " --deep t.deep.exr" + options)).status,
              0);
    EXPECT_EQ(pixent::test::read_text(dir / "r/pass1.deep.exr"),
              pixent::test::read_text(dir / "t.deep.exr"));
    Imf::DeepScanLineInputFile file((dir / "r/final.deep.exr").string().c_str());
    const Imf::Header& header = file.header();
    EXPECT_EQ(header.compression(), Imf::RLE_COMPRESSION);
    const auto* depth = header.findTypedAttribute<Imf::IntAttribute>("pixent:max_depth");
    ASSERT_NE(depth, nullptr);
    EXPECT_EQ(depth->value(), 2);
    const auto* background =
        header.findTypedAttribute<Imf::V3fAttribute>("pixent:background");
    ASSERT_NE(background, nullptr);
    EXPECT_EQ(background->value(), Imath::V3f(0.5f, 0.25f, 1.0f));
    // A wrong value is the same one-line usage error in both programs
    for (const std::string& program :
         {std::string(PIXENT_TRACE), std::string(PIXENT_RENDER)}) {
        const auto r = run_shell(dir, quote(program) + " -o x.exr --background 1,2");
        EXPECT_EQ(r.status, 2);
        EXPECT_EQ(pixent::test::lines(r.err).size(), 1u) << r.err;
        EXPECT_NE(r.err.find(": --background takes three non-negative numbers r,g,b, not "
                             "'1,2' (see --help)"),
                  std::string::npos)
            << r.err;
    }
}

// Both programs' --help give each shared option the same line.
TEST(TraceOptions, BothHelpsListTheSharedOptionsAlike) {
    const std::string trace_help = run_shell(quote(PIXENT_TRACE) + " --help").out;
    const std::string render_help = run_shell(quote(PIXENT_RENDER) + " --help").out;
    for (const char* flag :
         {"--width", "--height", "--seed", "--camera", "--max-depth", "--background",
          "--no-specular", "--deep-compression", "--max-memory"}) {
        SCOPED_TRACE(flag);
        const auto in_trace = option_lines(trace_help, flag);
        ASSERT_EQ(in_trace.size(), 1u) << trace_help;
        EXPECT_EQ(in_trace, option_lines(render_help, flag));
    }
}
