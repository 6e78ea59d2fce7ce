// File types are what their names say, and each mistake with one gets one line: an
// OpenEXR output named otherwise, a flat image in the format of its name, a maps file or
// a flat image given as the sample-count map, a file that is not OpenEXR or not glTF,
// an output in a folder that does not exist, an unknown map and nothing to write
// (docs/file-formats.md sections 1 and 5).
#include "sampler/core/output_file.h"
#include "sampler/format/deep_writer.h"
#include "sampler/format/spp_map.h"
#include "tests/hardening/hardening_env.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

namespace pixent::test {
namespace {

// Runs a program in `dir`, so that its messages name the files as given here.
RunResult run_in(const fs::path& dir, std::vector<std::string> argv) {
    argv[0] = program(argv[0]);
    RunOptions options;
    options.dir = dir;
    return run(argv, options);
}

// A refused run: its status, `line` alone on stderr, and `dir` as it was before.
void expect_refused(const RunResult& r, int status, const std::string& line,
                    const fs::path& dir, const std::vector<std::string>& before) {
    EXPECT_EQ(r.signal, 0);
    EXPECT_EQ(r.status, status) << r.err;
    EXPECT_EQ(r.err, line + "\n");
    EXPECT_EQ(listing(dir), before);
}

// The box at 16x16, 2 rays a pixel: pass1.exr, pass1.deep.exr, and from them maps.exr
// and spp.exr.
void first_pass(const fs::path& dir) {
    const std::string box = cornell_box().string();
    ASSERT_EQ(
        run_in(dir, {"pixent-trace", box, "--width", "16", "--height", "16", "--spp", "2",
                     "-o", "pass1.exr", "--deep", "pass1.deep.exr", "--quiet"})
            .status,
        0);
    ASSERT_EQ(run_in(dir, {"pixent-sample", "pass1.deep.exr", "--maps", "maps.exr", "-o",
                           "spp.exr", "--quiet"})
                  .status,
              0);
}

TEST(FileTypes, OpenExrOutputsNeedAnExrName) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    const auto before = listing(dir);
    const std::string box = cornell_box().string();
    const std::string tail = " is OpenEXR: give a name ending in .exr (see --help)";
    for (const char* name : {"d.png", "d.deep", "d"})
        expect_refused(
            run_in(dir, {"pixent-trace", box, "--width", "8", "--deep", name}), 2,
            std::string("pixent-trace: --deep ") + name + ": a deep file" + tail, dir,
            before);
    expect_refused(run_in(dir, {"pixent-sample", "pass1.deep.exr", "-o", "s.png"}), 2,
                   "pixent-sample: -o s.png: an spp map" + tail, dir, before);
    expect_refused(run_in(dir, {"pixent-sample", "pass1.deep.exr", "--maps", "m.png"}), 2,
                   "pixent-sample: --maps m.png: a maps file" + tail, dir, before);
    // The name's case does not matter
    const RunResult upper =
        run_in(dir, {"pixent-sample", "pass1.deep.exr", "-o", "S.EXR", "--quiet"});
    EXPECT_EQ(upper.status, 0) << upper.err;
    EXPECT_TRUE(fs::exists(dir / "S.EXR"));
}

// The flat image in the format its name says, display-encoded as oiiotool's
// --colorconvert linear sRGB -d uint8 would.
TEST(FileTypes, FlatImagesTakeTheFormatOfTheirName) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    OIIO::ImageBuf linear((dir / "pass1.exr").string());
    ASSERT_TRUE(linear.read()) << linear.geterror();
    // PNG and TIFF keep the alpha: R G B A, the EXR's first four channels
    const OIIO::ImageBuf srgb = OIIO::ImageBufAlgo::colorconvert(
        OIIO::ImageBufAlgo::channels(linear, 4, {}), "linear", "sRGB");
    for (const auto& [name, format] : std::vector<std::pair<std::string, std::string>>{
             {"a.png", "png"}, {"a.tif", "tiff"}, {"a.jpg", "jpeg"}}) {
        SCOPED_TRACE(name);
        const RunResult r =
            run_in(dir, {"pixent-trace", cornell_box().string(), "--width", "16",
                         "--height", "16", "--spp", "2", "-o", name, "--quiet"});
        ASSERT_EQ(r.status, 0) << r.err;
        auto in = OIIO::ImageInput::open((dir / name).string());
        ASSERT_TRUE(in) << OIIO::geterror();
        EXPECT_EQ(std::string(in->format_name()), format);
        EXPECT_EQ(in->spec().format, OIIO::TypeDesc::UINT8);
        EXPECT_EQ(in->spec().width, 16);
        if (format == "jpeg")
            continue; // lossy
        // The same file as oiiotool's --colorconvert linear sRGB -d uint8 writes it:
        // PNG keeps its colour unassociated, so 8 bits round it after the division by A
        const fs::path expected =
            dir / ("expected" + fs::path(name).extension().string());
        ASSERT_TRUE(srgb.write(expected.string(), OIIO::TypeDesc::UINT8));
        OIIO::ImageBuf image((dir / name).string()), want(expected.string());
        ASSERT_TRUE(image.read(0, 0, true, OIIO::TypeDesc::FLOAT));
        EXPECT_EQ(image.nchannels(), 4);
        const auto diff = OIIO::ImageBufAlgo::compare(image, want, 0, 0);
        EXPECT_EQ(diff.nfail, 0u) << "max error " << diff.maxerror;
    }
}

TEST(FileTypes, OnlyASampleCountMapServesAsOne) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    const auto before = listing(dir);
    auto resume_with = [&](const std::string& map) {
        return run_in(dir, {"pixent-trace", cornell_box().string(), "--spp-map", map,
                            "--resume", "pass1.deep.exr", "-o", "final.exr", "--quiet"});
    };
    expect_refused(resume_with("maps.exr"), 1,
                   "pixent-trace: maps.exr: not a sample-count map (it is a maps file: "
                   "give spp.exr)",
                   dir, before);
    expect_refused(resume_with("pass1.exr"), 1,
                   "pixent-trace: pass1.exr: not a sample-count map (no spp channel)",
                   dir, before);
    expect_refused(resume_with("pass1.deep.exr"), 1,
                   "pixent-trace: pass1.deep.exr: a deep image, not a sample-count map",
                   dir, before);
    // Every caller of read_spp_map
    const auto map = read_spp_map((dir / "maps.exr").string());
    ASSERT_FALSE(map);
    EXPECT_NE(map.error().find("it is a maps file"), std::string::npos) << map.error();
}

TEST(FileTypes, AFileThatIsNotOpenExrIsSaidToBeSo) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    write_png_header(dir / "image.png", 16, 16);
    write_text(dir / "empty.exr", "");
    const auto before = listing(dir);
    for (const char* name : {"image.png", "empty.exr"}) {
        SCOPED_TRACE(name);
        const std::string line = std::string(": ") + name + ": not an OpenEXR file";
        expect_refused(run_in(dir, {"pixent-sample", name, "-o", "s.exr", "--quiet"}), 1,
                       "pixent-sample" + line, dir, before);
        expect_refused(run_in(dir, {"pixent-trace", cornell_box().string(), "--spp-map",
                                    "spp.exr", "--resume", name, "-o", "f.exr"}),
                       1, "pixent-trace" + line, dir, before);
        expect_refused(run_in(dir, {"pixent-trace", cornell_box().string(), "--spp-map",
                                    name, "--resume", "pass1.deep.exr", "-o", "f.exr"}),
                       1, "pixent-trace" + line, dir, before);
    }
    // The plugin, opened by its own name, says the same
    OIIO::attribute("plugin_searchpath", PIXENT_HARDENING_PLUGIN_DIR);
    auto in = OIIO::ImageInput::open((dir / "image.png.pixent").string());
    EXPECT_FALSE(in);
    const std::string error = OIIO::geterror();
    EXPECT_NE(error.find("image.png: not an OpenEXR file"), std::string::npos) << error;
}

TEST(FileTypes, AFileThatIsNotGltfIsSaidToBeSo) {
    const fs::path dir = scratch_dir();
    write_text(dir / "scene.blend", "BLENDER-v300REND\x08\x00\x00\x00");
    write_text(dir / "scene.glb", "GLBX not a container");
    write_text(dir / "empty.gltf", "");
    write_text(dir / "broken.gltf", "{\"asset\": {\"version\": \"2.0\"},\n \"nodes\": [");
    const auto before = listing(dir);
    for (const char* name : {"scene.blend", "scene.glb", "empty.gltf"})
        expect_refused(run_in(dir, {"pixent-trace", name, "-o", "a.exr"}), 1,
                       std::string("pixent-trace: ") + name +
                           ": not a glTF 2.0 file (.gltf or .glb)",
                       dir, before);
    // Broken JSON says where, without the JSON library's exception name
    const RunResult r = run_in(dir, {"pixent-trace", "broken.gltf", "-o", "a.exr"});
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("pixent-trace: broken.gltf: parse error at line 2", 0), 0u)
        << r.err;
    EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
    EXPECT_EQ(listing(dir), before);
}

TEST(FileTypes, AnOutputInAMissingFolderNamesTheGivenPath) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    const auto before = listing(dir);
    const std::string box = cornell_box().string();
    for (const char* option : {"-o", "--deep"})
        for (const char* name : {"nodir/a.exr", "nodir/a.png"}) {
            if (std::string(option) == "--deep" && std::string(name) == "nodir/a.png")
                continue;
            expect_refused(
                run_in(dir, {"pixent-trace", box, "--width", "8", option, name}), 1,
                std::string("pixent-trace: ") + name + ": cannot write: no such folder",
                dir, before);
        }
    for (const char* option : {"-o", "--maps"})
        expect_refused(run_in(dir, {"pixent-sample", "pass1.deep.exr", option,
                                    "nodir/a.exr", "--quiet"}),
                       1, "pixent-sample: nodir/a.exr: cannot write: no such folder", dir,
                       before);
    // The writers themselves: the temporary name never shows
    const std::string missing = (dir / "nodir" / "b.exr").string();
    const std::string line = missing + ": cannot write: no such folder";
    const std::vector<uint32_t> counts(4, 1);
    const Status spp =
        write_spp_map(missing, Imath::Box2i({0, 0}, {1, 1}), counts, SppMapInfo{});
    ASSERT_FALSE(spp);
    EXPECT_EQ(spp.error(), line);
    const auto deep = DeepWriter::create(missing, 2, 2, {}, DeepCompression::Zips);
    ASSERT_FALSE(deep);
    EXPECT_EQ(deep.error(), line);
    EXPECT_EQ(listing(dir), before);
}

TEST(FileTypes, AWriteErrorNamesTheOutputNotItsTemporaryName) {
    const std::string tmp = temporary_path("out/a.exr");
    const Error e =
        write_error("a.exr", tmp, "Cannot open image file \"" + tmp + "\". Disk full.");
    EXPECT_EQ(e.message,
              "a.exr: cannot write: Cannot open image file \"a.exr\". Disk full.");
}

TEST(FileTypes, AnUnknownMapIsAnsweredWithTheNearestAndEveryName) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    const auto before = listing(dir);
    const std::string maps =
        "the maps: R, G, B, spp, H.R, H.G, H.B, Q.R, Q.G, Q.B, Q, C.R, C.G, C.B, C, "
        "CB.R, CB.G, CB.B, CB, Hg, Qg, Cg, CgB, CgL, mitchell.R, mitchell.G, mitchell.B, "
        "mitchell, p, pd, blend, var, sigma, sigma3, halfbuf, relerr, relsigma, "
        "relsigma3, "
        "dispsigma, dispsigma3 (see --help)";
    const std::string cbb =
        ": --criterion: unknown map 'CBB' (did you mean CB?); " + maps;
    expect_refused(run_in(dir, {"pixent-sample", "pass1.deep.exr", "--criterion", "CBB",
                                "-o", "s.exr"}),
                   2, "pixent-sample" + cbb, dir, before);
    expect_refused(run_in(dir, {"pixent-render", "--criterion", "CBB", "-o", "out"}), 2,
                   "pixent-render" + cbb, dir, before);
    expect_refused(run_in(dir, {"pixent-sample", "pass1.deep.exr", "--criterion",
                                "mitchel", "-o", "s.exr"}),
                   2,
                   "pixent-sample: --criterion: unknown map 'mitchel' (did you mean "
                   "mitchell?); " +
                       maps,
                   dir, before);
    expect_refused(
        run_in(dir, {"pixent-render", "--criterion", "sharpness", "-o", "out"}), 2,
        "pixent-render: --criterion: unknown map 'sharpness'; " + maps, dir, before);
}

TEST(FileTypes, PixentSampleWithNothingToWriteIsAUsageError) {
    const fs::path dir = scratch_dir();
    first_pass(dir);
    const auto before = listing(dir);
    expect_refused(run_in(dir, {"pixent-sample", "pass1.deep.exr"}), 2,
                   "pixent-sample: nothing to write: give -o SPP.exr, --maps MAPS.exr "
                   "and/or --png DIR (see --help)",
                   dir, before);
}

} // namespace
} // namespace pixent::test
