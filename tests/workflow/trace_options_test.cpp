// The option set pixent-trace and pixent-render share (scene, camera, lights, depth and
// files), and the warning of a scene lit only by small emitters, as a user meets them.

#include "tests/support/run.h"
#include "tests/support/scratch.h"
#include "tests/tracer/gltf_fixture.h"

#include <OpenEXR/ImfDeepScanLineInputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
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

// DamagedHelmet's case: a grey quad filling most of the view, emissive through a
// texture that is `rest` but for a spot of `spot` x `spot` of its 64 x 64 texels at 1
// (the whole quad counts as an emitter), and no light.
std::string textured_emitter(const fs::path& dir, const std::string& name, int spot,
                             float rest = 0) {
    std::vector<float> texels(64 * 64 * 3, rest);
    const int first = (64 - spot) / 2; // the spot in the middle
    for (int y = first; y < first + spot; ++y)
        for (int x = first; x < first + spot; ++x)
            for (int c = 0; c < 3; ++c)
                texels[size_t(y * 64 + x) * 3 + c] = 1.0f;
    const std::string png = (dir / (name + ".png")).string();
    auto out = OIIO::ImageOutput::create(png);
    EXPECT_TRUE(out &&
                out->open(png, OIIO::ImageSpec(64, 64, 3, OIIO::TypeDesc::UINT8)) &&
                out->write_image(OIIO::TypeDesc::FLOAT, texels.data()) && out->close());
    const float positions[] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    const float uvs[] = {0, 1, 1, 1, 1, 0, 0, 0};
    const uint32_t indices[] = {0, 1, 2, 0, 2, 3};
    std::string bin(reinterpret_cast<const char*>(positions), sizeof positions);
    bin.append(reinterpret_cast<const char*>(uvs), sizeof uvs);
    bin.append(reinterpret_cast<const char*>(indices), sizeof indices);
    pixent::test::write_text(dir / (name + ".bin"), bin);
    const std::string gltf = R"({"asset":{"version":"2.0"},"scene":0,
 "scenes":[{"nodes":[0,1]}],
 "nodes":[{"mesh":0},{"camera":0,"translation":[0,0,3]}],
 "cameras":[{"type":"perspective","perspective":{"yfov":0.8,"aspectRatio":1,"znear":0.01}}],
 "buffers":[{"uri":")" + name +
                             R"(.bin","byteLength":104}],
 "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},
                {"buffer":0,"byteOffset":48,"byteLength":32},
                {"buffer":0,"byteOffset":80,"byteLength":24}],
 "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3",
               "min":[-1,-1,0],"max":[1,1,0]},
              {"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"},
              {"bufferView":2,"componentType":5125,"count":6,"type":"SCALAR"}],
 "images":[{"uri":")" + name +
                             R"(.png"}],
 "textures":[{"source":0}],
 "materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1]},
               "emissiveFactor":[1,1,1],"emissiveTexture":{"index":0}}],
 "meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2,
                           "material":0}]}]})";
    pixent::test::write_text(dir / (name + ".gltf"), gltf);
    return (dir / (name + ".gltf")).string();
}

// `text` without its leading spaces, each run of spaces inside it as one.
std::string single_spaced(const std::string& text) {
    std::string words;
    for (char c : text)
        if (c != ' ' || (!words.empty() && words.back() != ' '))
            words += c;
    return words;
}

// The lines of `text` that contain `what`, single-spaced.
std::vector<std::string> lines_with(const std::string& text, const std::string& what) {
    std::vector<std::string> found;
    for (const std::string& line : pixent::test::lines(text))
        if (line.find(what) != std::string::npos)
            found.push_back(single_spaced(line));
    return found;
}

// The entries of a --help that describe `flag`: its line and the lines it wraps onto,
// with runs of spaces as one.
std::vector<std::string> option_entries(const std::string& help,
                                        const std::string& flag) {
    std::vector<std::string> found;
    bool inside = false;
    for (const std::string& line : pixent::test::lines(help)) {
        const size_t text = line.find_first_not_of(' ');
        const bool wrapped = text != std::string::npos && text > 4 && line[text] != '-';
        if (inside && wrapped) {
            found.back().append(" ").append(line, text);
            continue;
        }
        inside = text == 4 && line.compare(4, flag.size() + 1, flag + " ") == 0;
        if (inside)
            found.push_back(line.substr(4));
    }
    for (std::string& entry : found)
        entry = single_spaced(entry);
    return found;
}

std::string trace(const std::string& args) {
    return quote(PIXENT_TRACE) + " --threads 2 " + args;
}

std::string render(const std::string& args) {
    return quote(PIXENT_RENDER) + " --threads 2 " + args;
}

} // namespace

// A scene lit only by emitters whose first pass is dark gets one warning naming
// --background, from both programs, however much of the view its emitters cover (the
// dim texture: an emission of 2/255 in sRGB, 0.0006 linear, over the whole quad); a
// large emitter, the Cornell box and --background get none.
TEST(TraceOptions, DarkScenesLitByEmittersAreWarnedOfByBothPrograms) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string small = floor_and_emitter(dir, 0.02f);
    const std::string large = floor_and_emitter(dir, 3.0f);
    const std::string helmet = textured_emitter(dir, "helmet", 2);
    const std::string dim = textured_emitter(dir, "dim", 0, 2.0f / 255);
    const std::string glowing = textured_emitter(dir, "glowing", 64);
    for (const std::string& command :
         {trace(quote(helmet) + " -o h.exr --width 32 --spp 1 --quiet"),
          trace(quote(dim) + " -o m.exr --width 32 --spp 1 --quiet"),
          render(quote(dim) + " -o rd --width 16 --spp 1 --budget 1 --quiet"),
          trace(quote(small) + " -o a.exr --width 32 --spp 1 --quiet"),
          render(quote(small) + " -o r --width 16 --spp 1 --budget 1 --quiet")}) {
        SCOPED_TRACE(command);
        const auto r = run_shell(dir, command);
        ASSERT_EQ(r.status, 0) << r.err;
        const auto warnings = lines_with(r.err, "warning");
        ASSERT_EQ(warnings.size(), 1u) << r.err;
        const std::string& scene = command.find(helmet) != std::string::npos ? helmet
                                   : command.find(dim) != std::string::npos  ? dim
                                                                             : small;
        EXPECT_NE(warnings[0].find(scene + ": lit only by emitters, and it renders dark "
                                           "(mean luminance "),
                  std::string::npos)
            << warnings[0];
        EXPECT_NE(warnings[0].find(", below 0.01); give --background"), std::string::npos)
            << warnings[0];
        EXPECT_NE(warnings[0].find("--background"), std::string::npos) << warnings[0];
    }
    for (const std::string& command :
         {trace(quote(small) + " -o b.exr --width 32 --spp 1 --background 1,1,1"),
          trace(quote(large) + " -o c.exr --width 32 --spp 1"),
          trace(quote(glowing) + " -o g.exr --width 32 --spp 1"),
          trace(quote(kBox) + " -o d.exr --width 32 --spp 1"),
          render(quote(small) +
                 " -o r2 --width 16 --spp 1 --budget 1 --background 1,1,1")}) {
        SCOPED_TRACE(command);
        const auto r = run_shell(dir, command);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(lines_with(r.err, "warning").empty()) << r.err;
    }
}

// A scene of one perspective and one orthographic camera: pixent renders the first,
// warns of the second, and `--camera 1` says why there is no camera 1.
TEST(TraceOptions, AnOrthographicCameraIsWarnedOfAndCountedApart) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string scene = floor_and_emitter(dir, 3.0f); // nodes: 2 meshes, camera
    std::string gltf = pixent::test::read_text(scene);
    auto insert = [&gltf](const std::string& after, const std::string& what) {
        const size_t at = gltf.find(after);
        ASSERT_NE(at, std::string::npos) << after;
        gltf.insert(at + after.size(), what);
    };
    insert("\"scenes\":[{\"nodes\":[", "3,");
    insert("\"znear\":0.01}}", ",{\"type\":\"orthographic\",\"orthographic\":{\"xmag\":1,"
                               "\"ymag\":1,\"zfar\":100,\"znear\":0.01}}");
    const size_t cameras = gltf.find("],\"cameras\"");
    ASSERT_NE(cameras, std::string::npos);
    gltf.insert(cameras, ",{\"camera\":1,\"translation\":[0,0,3]}");
    pixent::test::write_text(scene, gltf);

    const auto ok = run_shell(dir, trace(quote(scene) + " -o o.exr --width 8 --spp 1"));
    ASSERT_EQ(ok.status, 0) << ok.err;
    const auto warnings = lines_with(ok.err, "warning");
    ASSERT_EQ(warnings.size(), 1u) << ok.err;
    EXPECT_NE(warnings[0].find(scene + ": camera 1"), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[0].find("orthographic cameras are not supported, skipped"),
              std::string::npos)
        << warnings[0];

    const auto one = run_shell(dir, trace(quote(scene) + " -o o.exr --camera 1"));
    EXPECT_EQ(one.status, 1);
    EXPECT_EQ(one.err, "pixent-trace: " + scene +
                           ": no camera 1 (the scene has 1 perspective camera, 0 to 0, "
                           "and 1 orthographic, not supported)\n");
}

// pixent-render takes the camera, lights, depth and file options of pixent-trace, with
// the same meaning: its pass 1 is pixent-trace's pass with the same options.
TEST(TraceOptions, RenderTakesTheSceneCameraLightAndFileOptions) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string options = " --width 12 --height 10 --spp 2 --seed 4 --camera 0 "
                                "--max-depth 2 --background 0.5,0.25,1 "
                                "--no-specular --deep-compression rle --quiet";
    ASSERT_EQ(
        run_shell(dir, render(quote(kBox) + " -o r --budget 2 --keep-deep all" + options))
            .status,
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
        const std::string out = program == PIXENT_RENDER ? "x" : "x.exr";
        const auto r =
            run_shell(dir, quote(program) + " -o " + out + " --background 1,2");
        EXPECT_EQ(r.status, 2);
        EXPECT_EQ(pixent::test::lines(r.err).size(), 1u) << r.err;
        EXPECT_NE(r.err.find(": --background takes three non-negative numbers r,g,b, not "
                             "'1,2' (see --help)"),
                  std::string::npos)
            << r.err;
    }
}

// Both programs' --help describe each shared option in the same words.
TEST(TraceOptions, BothHelpsListTheSharedOptionsAlike) {
    const std::string trace_help = run_shell(quote(PIXENT_TRACE) + " --help").out;
    const std::string render_help = run_shell(quote(PIXENT_RENDER) + " --help").out;
    for (const char* flag :
         {"--width", "--height", "--seed", "--camera", "--max-depth", "--background",
          "--no-specular", "--deep-compression", "--max-memory"}) {
        SCOPED_TRACE(flag);
        const auto in_trace = option_entries(trace_help, flag);
        ASSERT_EQ(in_trace.size(), 1u) << trace_help;
        EXPECT_EQ(in_trace, option_entries(render_help, flag));
    }
}

// The shared section of the helps lists only what both programs take: --region,
// which pixent-render refuses, is listed by pixent-trace above it.
TEST(TraceOptions, TheSharedSectionHoldsOnlyWhatBothProgramsTake) {
    const std::string trace_help = run_shell(quote(PIXENT_TRACE) + " --help").out;
    const std::string shared = "(pixent-trace and pixent-render):";
    const size_t section = trace_help.find(shared), region = trace_help.find("--region");
    ASSERT_NE(section, std::string::npos) << trace_help;
    ASSERT_NE(region, std::string::npos) << trace_help;
    EXPECT_LT(region, section);
    const auto refused = run_shell(quote(PIXENT_RENDER) + " -o r --region 0,0,1,1");
    EXPECT_EQ(refused.status, 2);
    EXPECT_EQ(run_shell(quote(PIXENT_RENDER) + " --help").out.find("--region "),
              std::string::npos);
}

// pixent-sample's --help names the criterion a run without --criterion records.
TEST(TraceOptions, SampleHelpNamesTheCriterionItRuns) {
    const fs::path dir = pixent::test::scratch_dir();
    ASSERT_EQ(run_shell(dir, trace(quote(kBox) + " -o p.exr --deep p.deep.exr --width 8 "
                                                 "--spp 2 --quiet"))
                  .status,
              0);
    ASSERT_EQ(
        run_shell(dir, quote(PIXENT_SAMPLE) + " p.deep.exr -o spp.exr --quiet").status,
        0);
    const std::string ran = OIIO::ImageBuf((dir / "spp.exr").string())
                                .spec()
                                .get_string_attribute("pixent:criterion");
    ASSERT_FALSE(ran.empty());
    const auto entry =
        option_entries(run_shell(quote(PIXENT_SAMPLE) + " --help").out, "--criterion");
    ASSERT_EQ(entry.size(), 1u);
    EXPECT_NE(entry[0].find("(" + ran + ")"), std::string::npos) << entry[0];
}

// pixent-render -o takes a folder: an image's name is refused before anything is made.
TEST(TraceOptions, RenderRefusesAnImageNameForItsFolder) {
    const fs::path dir = pixent::test::scratch_dir();
    for (const char* name : {"render.exr", "out.PNG", "a.tif"}) {
        const auto r = run_shell(dir, render(quote(kBox) + " -o " + name + " --width 8"));
        EXPECT_EQ(r.status, 2) << name;
        EXPECT_EQ(r.err, std::string("pixent-render: -o ") + name +
                             ": names an image file; -o is the folder of every result "
                             "(e.g. -o " +
                             fs::path(name).stem().string() + ") (see --help)\n");
        EXPECT_FALSE(fs::exists(dir / name)) << name;
    }
}

// An image too large for --max-memory says how much it needs and names the option:
// 100000 x 100000 pixels of 96 bytes (ten double sums and four counts) are 894.1 GiB.
TEST(TraceOptions, AnImageBeyondTheMemoryLimitSaysTheSizesAndTheOption) {
    const fs::path dir = pixent::test::scratch_dir();
    const auto r =
        run_shell(dir, trace(quote(kBox) + " -o big.exr --width 100000 --height 100000 "
                                           "--max-memory 1G"));
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err, "pixent-trace: " + kBox +
                         ": an image of 100000x100000 pixels needs 894.1 GB, more than "
                         "--max-memory 1.0 GB allows\n");
}

// Off a terminal (stdin /dev/null, stdout a file) every --help is wrapped to 80 columns,
// the same bytes each time.
TEST(TraceOptions, EveryHelpIsEightyColumnsWideOffATerminal) {
    for (const char* program : {PIXENT_TRACE, PIXENT_SAMPLE, PIXENT_RENDER}) {
        SCOPED_TRACE(program);
        const auto help = run_shell(quote(program) + " --help");
        ASSERT_EQ(help.status, 0);
        size_t widest = 0;
        for (const std::string& line : pixent::test::lines(help.out)) {
            // columns: UTF-8 characters, the bytes that do not continue one
            const size_t columns =
                size_t(std::count_if(line.begin(), line.end(), [](char c) {
                    return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
                }));
            EXPECT_LE(columns, 80u) << line;
            widest = std::max(widest, columns);
        }
        EXPECT_GE(widest, 70u) << help.out; // wrapped at 80, not at a narrower width
        EXPECT_EQ(run_shell(quote(program) + " --help").out, help.out);
    }
}
