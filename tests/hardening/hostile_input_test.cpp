// Hostile inputs: small files whose headers claim huge sizes. Each program refuses them
// before allocating, with one line "program: file: problem" and exit status 1.
#include "tests/hardening/hardening_env.h"

#include "sampler/format/deep_reader.h"

#include <OpenImageIO/imageio.h>

#include <gtest/gtest.h>

namespace pixent::test {
namespace {

// One line on stderr, naming the program and the file, and exit status 1.
void expect_refused(const RunResult& r, const std::string& program, const fs::path& file,
                    const std::string& words = {}) {
    EXPECT_EQ(r.signal, 0) << r.err;
    EXPECT_EQ(r.status, 1) << r.err;
    const auto err = lines(r.err);
    ASSERT_EQ(err.size(), 1u) << r.err;
    EXPECT_EQ(err[0].rfind(program + ": " + file.string() + ": ", 0), 0u) << err[0];
    if (!words.empty()) {
        EXPECT_NE(err[0].find(words), std::string::npos) << err[0];
    }
}

TEST(HostileInput, DeepDataWindowOf100000SquaredIsRefusedBySample) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "huge.exr";
    write_tiny_deep(deep, 1, 1);
    claim_data_window(deep, 99999, 99999);
    // 10^10 pixels of 8 bytes: more than the 1 GB limit, and than half of any CI machine.
    expect_refused(run({program("pixent-sample"), deep.string(), "-o",
                        (dir / "spp.exr").string(), "--max-memory", "1G", "--quiet"}),
                   "pixent-sample", deep, "100000x100000");
    expect_refused(run({program("pixent-sample"), deep.string(), "-o",
                        (dir / "spp.exr").string(), "--quiet"}),
                   "pixent-sample", deep);
    EXPECT_FALSE(fs::exists(dir / "spp.exr"));
}

TEST(HostileInput, DeepDataWindowOf100000SquaredIsRefusedByResume) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "huge.exr";
    write_tiny_deep(deep, 1, 1);
    claim_data_window(deep, 99999, 99999);
    const fs::path map = dir / "spp.exr";
    write_tiny_spp_map(map, 1, 1, 2);
    const auto r = run({program("pixent-trace"), cornell_box().string(), "--spp-map",
                        map.string(), "--resume", deep.string(), "-o",
                        (dir / "out.exr").string(), "--max-memory", "1G", "--quiet"});
    expect_refused(r, "pixent-trace", deep);
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

TEST(HostileInput, DeepDataWindowOf100000SquaredIsRefusedByThePlugin) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "huge.exr";
    write_tiny_deep(deep, 1, 1);
    claim_data_window(deep, 99999, 99999);
    OIIO::attribute("plugin_searchpath", PIXENT_HARDENING_PLUGIN_DIR);
    OIIO::ImageSpec config;
    config.attribute("pixent:max_memory", "1G");
    auto in = OIIO::ImageInput::open(deep.string() + ".pixent", &config);
    EXPECT_FALSE(in);
    const std::string error = OIIO::geterror();
    EXPECT_NE(error.find("memory"), std::string::npos) << error;
    // The default limit (half of physical memory) refuses it too.
    auto in_default = OIIO::ImageInput::open(deep.string() + ".pixent");
    EXPECT_FALSE(in_default);
    EXPECT_NE(OIIO::geterror().find("memory"), std::string::npos);
}

TEST(HostileInput, PluginRefusesABadMemoryOption) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "tiny.exr";
    write_tiny_deep(deep, 2, 2);
    OIIO::attribute("plugin_searchpath", PIXENT_HARDENING_PLUGIN_DIR);
    OIIO::ImageSpec config;
    config.attribute("pixent:max_memory", "lots");
    EXPECT_FALSE(OIIO::ImageInput::open(deep.string() + ".pixent", &config));
    EXPECT_NE(OIIO::geterror().find("pixent:max_memory"), std::string::npos);
    // 0 is no limit, which a production run never has: refused, as --max-memory 0 is.
    for (const auto& zero : {OIIO::ParamValue("pixent:max_memory", "0"),
                             OIIO::ParamValue("pixent:max_memory", 0)}) {
        OIIO::ImageSpec none;
        none.attribute(zero.name(), zero.type(), zero.data());
        EXPECT_FALSE(OIIO::ImageInput::open(deep.string() + ".pixent", &none));
        EXPECT_NE(
            OIIO::geterror().find("pixent:max_memory: expected a size in bytes above 0"),
            std::string::npos);
    }
    OIIO::ImageSpec fine;
    fine.attribute("pixent:max_memory", "16M");
    auto in = OIIO::ImageInput::open(deep.string() + ".pixent", &fine);
    ASSERT_TRUE(in) << OIIO::geterror();
    EXPECT_EQ(in->spec().width, 2);
}

// Four lines of one pixel, each claiming 2^30 samples: 2^32 in all, which a 32-bit sum
// would see as 0.
TEST(HostileInput, SampleCountsSummingPast32BitsAreRefused) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "counts.exr";
    write_tiny_deep(deep, 1, 4);
    claim_sample_counts(deep, 1, 4, 1u << 30);
    const auto r = run({program("pixent-sample"), deep.string(), "-o",
                        (dir / "spp.exr").string(), "--max-memory", "1G", "--quiet"});
    expect_refused(r, "pixent-sample", deep);
    EXPECT_FALSE(fs::exists(dir / "spp.exr"));
}

// One pixel of 10^7 samples in a 20 KB file. Reading its chunk (rows 0-3) is counted,
// by docs/hardening.md, as 6 bytes a sample of the chunk (R read as FLOAT, 4, and the
// HALF block OpenEXR unpacks, 2) and 44 a sample of the largest pixel (its cleaned
// rays): (10^7 + 15) * 6 + 10^7 * 44 = 500000090 bytes, over a limit of 256M. Read
// whole, it took 500 MB (peak RSS); the program runs with a data segment of 384M, so
// a refusal that came only after allocating would show as "out of memory".
constexpr uint32_t kHeavySamples = 10000000;
const std::string kHeavyRead = "rows 0-3 need 500000090 bytes to read (pixel (1, 1) "
                               "holds 10000000 samples)";

TEST(HostileInput, OnePixelOfManySamplesIsRefusedWithinTheLimit) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "heavy.exr";
    write_deep_pixel_of(deep, kHeavySamples);
    EXPECT_LT(fs::file_size(deep), 100000u);
    // The file is one chunk: two threads read no more of it at once than one
    for (const char* threads : {"1", "2"}) {
        const auto r = run_shell(
            "ulimit -d 393216 && exec " + quote(program("pixent-sample")) + " " +
            quote(deep.string()) + " -o " + quote((dir / "spp.exr").string()) +
            " --max-memory 256M --quiet --threads " + threads);
        expect_refused(r, "pixent-sample", deep,
                       kHeavyRead + ": more than the memory limit of 268435456 bytes; "
                                    "--max-memory of at least 500000090 would read it");
        EXPECT_EQ(listing(dir), std::vector<std::string>{"heavy.exr"});
    }
}

// The reader's count, chunk by chunk: rows 0-1 hold 7 + 1000 samples, so 1007 * 6 +
// 1000 * 76 = 82042 bytes; two chunks read at once need twice that.
TEST(HostileInput, ChunksReadAtOnceShareTheLimit) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "heavy.exr";
    write_deep_pixel_of(deep, 1000);
    for (const uint64_t limit : {164083u, 164084u}) {
        DeepReaderOptions options;
        options.max_memory = limit;
        options.rows_per_chunk = 2;
        options.bytes_per_ray = 76;
        options.chunks_at_once = 2;
        auto reader = DeepReader::open(deep.string(), options);
        ASSERT_TRUE(reader) << reader.error();
        DeepChunk chunk;
        const Status s = (*reader)->read_chunk(0, chunk);
        if (limit == 164084u) {
            EXPECT_TRUE(s) << s.error();
            EXPECT_EQ(chunk.sample_count(), 1007u);
            continue;
        }
        ASSERT_FALSE(s);
        EXPECT_EQ(s.error(),
                  deep.string() +
                      ": rows 0-1 need 82042 bytes to read (pixel (1, 1) holds "
                      "1000 samples), 2 chunks read at once: more than the "
                      "memory limit of 164083 bytes; --max-memory of at least "
                      "164084 would read it");
        EXPECT_TRUE(chunk.channel(DeepChannel::R).empty());
    }
}

TEST(HostileInput, OnePixelOfManySamplesIsRefusedByThePlugin) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "heavy.exr";
    write_deep_pixel_of(deep, kHeavySamples);
    OIIO::attribute("plugin_searchpath", PIXENT_HARDENING_PLUGIN_DIR);
    OIIO::ImageSpec config;
    config.attribute("pixent:max_memory", "256M");
    auto in = OIIO::ImageInput::open(deep.string() + ".pixent", &config);
    const std::string error = in ? in->geterror() : OIIO::geterror();
    EXPECT_FALSE(in);
    EXPECT_EQ(lines(error).size(), 1u) << error;
    EXPECT_EQ(error.rfind(deep.string() + ": " + kHeavyRead, 0), 0u) << error;
    EXPECT_NE(error.find("more than the memory limit of 268435456 bytes; "
                         "pixent:max_memory of at least "),
              std::string::npos)
        << error;
}

// 2 * 1000^2 = 2000000 triangles in a 48 MB GLB: its meshes (1001^2 * 24 + 2000000 * 12
// = 48048024 bytes) and tables (12 a triangle) fit in 256M, but not with Embree's 160
// bytes a triangle. Built, it took 413 MB (peak RSS); the program runs with a data
// segment of 400M, so a refusal that came only from the build would show as Embree's
// "out of memory".
TEST(HostileInput, SceneWhoseBvhIsOverTheLimitIsRefusedBeforeTheBuild) {
    const fs::path dir = scratch_dir();
    const fs::path scene = dir / "grid.glb";
    write_grid_glb(scene, 1001);
    fs::create_directory(dir / "o");
    const auto r =
        run_shell("ulimit -d 409600 && exec " + quote(program("pixent-trace")) + " " +
                  quote(scene.string()) + " -o " + quote((dir / "o/x.exr").string()) +
                  " --width 8 --height 8 --spp 1 --max-memory 256M --quiet");
    expect_refused(r, "pixent-trace", scene,
                   "its 2000000 triangles need 392048024 bytes (373.9 MB) to trace "
                   "(meshes and textures 48048024, tables 24000000, Embree 320000000), "
                   "more than --max-memory 268435456 bytes (256.0 MB) allows");
    EXPECT_TRUE(listing(dir / "o").empty());
}

TEST(HostileInput, SppMapOf100000SquaredIsRefusedByTrace) {
    const fs::path dir = scratch_dir();
    const fs::path map = dir / "spp.exr";
    write_tiny_spp_map(map, 1, 1, 4);
    claim_data_window(map, 99999, 99999);
    const auto r = run({program("pixent-trace"), cornell_box().string(), "--spp-map",
                        map.string(), "-o", (dir / "out.exr").string(), "--width", "8",
                        "--height", "8", "--max-memory", "1G", "--quiet"});
    expect_refused(r, "pixent-trace", map);
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

// OpenEXR 3.1 allocates a flat file's line buffers on open, sized in int: a row of
// 2^29 pixels is refused from the header, whatever the memory limit.
TEST(HostileInput, SppMapRowBeyondOpenExrIsRefusedByTrace) {
    const fs::path dir = scratch_dir();
    const fs::path map = dir / "spp.exr";
    write_tiny_spp_map(map, 1, 1, 4);
    claim_data_window(map, (1 << 29) - 1, 0);
    const auto r = run({program("pixent-trace"), cornell_box().string(), "--spp-map",
                        map.string(), "-o", (dir / "out.exr").string(), "--width", "8",
                        "--height", "8", "--quiet"});
    expect_refused(r, "pixent-trace", map, "beyond what OpenEXR can read");
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

// A 16777216 x 4 window in a 600-byte map: refused from the header, before OpenEXR's
// line buffers are allocated, by the memory limit.
TEST(HostileInput, SppMapWindowOverTheLimitIsRefusedFromTheHeader) {
    const fs::path dir = scratch_dir();
    const fs::path map = dir / "spp.exr";
    write_tiny_spp_map(map, 1, 1, 4);
    claim_data_window(map, (1 << 24) - 1, 3);
    const auto r = run({program("pixent-trace"), cornell_box().string(), "--spp-map",
                        map.string(), "-o", (dir / "out.exr").string(), "--width", "8",
                        "--height", "8", "--max-memory", "64M", "--quiet"});
    expect_refused(r, "pixent-trace", map, "16777216x4 pixels needs more memory");
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

TEST(HostileInput, DeepRowBeyondOpenExrIsRefusedBySample) {
    const fs::path dir = scratch_dir();
    const fs::path deep = dir / "wide.exr";
    write_tiny_deep(deep, 1, 1);
    claim_data_window(deep, (1 << 29) - 1, 0);
    expect_refused(run({program("pixent-sample"), deep.string(), "-o",
                        (dir / "spp.exr").string(), "--quiet"}),
                   "pixent-sample", deep, "beyond what OpenEXR can read");
    EXPECT_FALSE(fs::exists(dir / "spp.exr"));
}

TEST(HostileInput, ImageOf100000SquaredIsRefusedBeforeRendering) {
    const fs::path dir = scratch_dir();
    const auto r = run({program("pixent-trace"), cornell_box().string(), "--width",
                        "100000", "--height", "100000", "-o", (dir / "out.exr").string(),
                        "--max-memory", "1G", "--quiet"});
    expect_refused(r, "pixent-trace", cornell_box(), "memory");
    EXPECT_TRUE(listing(dir).empty());
}

// A GLB whose BIN chunk claims 20 bytes where the file holds 16: tinygltf 2.7 copied
// past the end of its buffer (fuzz-gltf, under ASan). Refused from the container.
TEST(HostileInput, GlbChunkPastTheEndIsRefused) {
    const fs::path dir = scratch_dir();
    const fs::path scene = dir / "chunk.glb";
    std::string json = R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":16}]})";
    json.resize((json.size() + 3) / 4 * 4, ' ');
    auto u32 = [](uint32_t v) {
        return std::string(reinterpret_cast<const char*>(&v), 4);
    };
    const std::string bin(16, '\x01');
    const uint32_t length = uint32_t(12 + 8 + json.size() + 8 + bin.size());
    write_text(scene, "glTF" + u32(2) + u32(length) + u32(uint32_t(json.size())) +
                          "JSON" + json + u32(20) + std::string("BIN\0", 4) + bin);
    const auto r = run({program("pixent-trace"), scene.string(), "-o",
                        (dir / "out.exr").string(), "--width", "8", "--quiet"});
    expect_refused(r, "pixent-trace", scene, "claims 20 bytes, past the end of the file");
    EXPECT_TRUE(fs::exists(scene));
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

// A glTF document with a 36-byte buffer and an accessor claiming 2^31 VEC3 floats.
TEST(HostileInput, GltfAccessorCountOf2To31IsRefused) {
    const fs::path dir = scratch_dir();
    const fs::path scene = dir / "accessor.gltf";
    write_text(scene, R"({
  "asset": {"version": "2.0"},
  "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
  "buffers": [{"byteLength": 36,
    "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}],
  "bufferViews": [{"buffer": 0, "byteLength": 36}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2147483648, "type": "VEC3",
                 "min": [0, 0, 0], "max": [1, 1, 0]}]
})");
    for (const std::string tool : {"pixent-trace", "pixent-render"}) {
        const fs::path out = dir / (tool + "-out");
        const auto r =
            tool == "pixent-trace"
                ? run({program(tool), scene.string(), "-o", (out.string() + ".exr"),
                       "--max-memory", "1G", "--quiet"})
                : run({program(tool), scene.string(), "-o", out.string(), "--max-memory",
                       "1G", "--quiet"});
        expect_refused(r, tool, scene, "accessor 0");
        EXPECT_FALSE(fs::exists(out.string() + ".exr"));
    }
}

// A texture whose PNG header claims 100000 x 100000 RGBA texels (2.6 TB as floats).
TEST(HostileInput, TextureOf100000SquaredIsRefused) {
    const fs::path dir = scratch_dir();
    write_png_header(dir / "huge.png", 100000, 100000);
    const fs::path scene = dir / "textured.gltf";
    write_text(scene, R"({
  "asset": {"version": "2.0"},
  "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
  "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
  "textures": [{"source": 0}],
  "images": [{"uri": "huge.png"}],
  "buffers": [{"byteLength": 60,
    "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAIA/"}],
  "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 24}],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
    {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}]
})");
    const auto r = run({program("pixent-trace"), scene.string(), "-o",
                        (dir / "out.exr").string(), "--max-memory", "1G", "--quiet"});
    expect_refused(r, "pixent-trace", scene, "image 0");
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

TEST(HostileInput, MaxMemoryMustBeASize) {
    for (const std::string tool : {"pixent-trace", "pixent-sample", "pixent-render"}) {
        const auto r = run({program(tool), "x", "-o", "y", "--max-memory", "-3"});
        EXPECT_EQ(r.status, 2) << tool << ": " << r.err;
        EXPECT_NE(r.err.find("--max-memory"), std::string::npos) << r.err;
    }
}

} // namespace
} // namespace pixent::test
