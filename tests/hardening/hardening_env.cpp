#include "tests/hardening/hardening_env.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <sys/mman.h>

namespace pixent::test {

std::string program(const std::string& name) {
    return (fs::path(PIXENT_HARDENING_BIN_DIR) / name).string();
}

fs::path repo_dir() {
    return PIXENT_HARDENING_REPO_DIR;
}

fs::path cornell_box() {
    return repo_dir() / "data/cornell-box/cornell-box.gltf";
}

std::vector<std::string> listing(const fs::path& dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

void write_tiny_spp_map(const fs::path& path, int width, int height, float value) {
    Imf::Header header(width, height);
    header.compression() = Imf::NO_COMPRESSION;
    header.channels().insert("spp", Imf::Channel(Imf::FLOAT));
    std::vector<float> values(size_t(width) * size_t(height), value);
    Imf::OutputFile file(path.c_str(), header);
    Imf::FrameBuffer fb;
    fb.insert("spp", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data()),
                                sizeof(float), sizeof(float) * size_t(width)));
    file.setFrameBuffer(fb);
    file.writePixels(height);
}

void write_spp_map_with(const fs::path& path, int width, int height, uint32_t value,
                        int x, int y, uint32_t odd, bool as_uint) {
    Imf::Header header(width, height);
    header.compression() = Imf::NO_COMPRESSION;
    const Imf::PixelType type = as_uint ? Imf::UINT : Imf::FLOAT;
    header.channels().insert("spp", Imf::Channel(type));
    std::vector<uint32_t> counts(size_t(width) * size_t(height), value);
    counts[size_t(y) * size_t(width) + size_t(x)] = odd;
    std::vector<float> floats(counts.begin(), counts.end());
    char* base = as_uint ? reinterpret_cast<char*>(counts.data())
                         : reinterpret_cast<char*>(floats.data());
    Imf::OutputFile file(path.c_str(), header);
    Imf::FrameBuffer fb;
    fb.insert("spp", Imf::Slice(type, base, 4, 4 * size_t(width)));
    file.setFrameBuffer(fb);
    file.writePixels(height);
}

namespace {

std::string read_bytes(const fs::path& path) {
    return read_text(path);
}

template <typename T>
T get(const std::string& bytes, size_t at) {
    T v;
    std::memcpy(&v, bytes.data() + at, sizeof v);
    return v;
}

template <typename T>
void put(std::string& bytes, size_t at, T v) {
    std::memcpy(bytes.data() + at, &v, sizeof v);
}

// The offset just past the header's terminating null byte (single-part file).
size_t header_end(const std::string& bytes) {
    size_t at = 8; // magic, version
    while (bytes.at(at) != '\0') {
        at = bytes.find('\0', at) + 1; // name
        at = bytes.find('\0', at) + 1; // type
        const int32_t size = get<int32_t>(bytes, at);
        at += 4 + size_t(size);
    }
    return at + 1;
}

} // namespace

void claim_data_window(const fs::path& path, int xmax, int ymax) {
    std::string bytes = read_bytes(path);
    const std::string key("dataWindow\0box2i\0", 17);
    const size_t at = bytes.find(key);
    if (at == std::string::npos)
        throw std::runtime_error("no dataWindow in " + path.string());
    const size_t box = at + key.size() + 4;
    put<int32_t>(bytes, box + 8, xmax);
    put<int32_t>(bytes, box + 12, ymax);
    // Room for the claimed image's line offset table, which OpenEXR reads on open; the
    // zero offsets make it rebuild the table from the one real chunk.
    bytes.append(size_t(ymax + 1) * 8, '\0');
    write_text(path, bytes);
}

void claim_sample_counts(const fs::path& path, int width, int height, uint32_t count) {
    std::string bytes = read_bytes(path);
    const size_t table = header_end(bytes);
    for (int line = 0; line < height; ++line) {
        const uint64_t chunk = get<uint64_t>(bytes, table + 8 * size_t(line));
        // y, packed count table size, packed data size, unpacked data size, the table
        const size_t counts = size_t(chunk) + 4 + 8 + 8 + 8;
        for (int x = 0; x < width; ++x)
            put<int32_t>(bytes, counts + 4 * size_t(x), int32_t(count * uint32_t(x + 1)));
    }
    write_text(path, bytes);
}

void write_deep_pixel_of(const fs::path& path, uint32_t samples) {
    const int width = 4, height = 4, heavy = 1 * width + 1;
    Imf::Header header(width, height);
    header.compression() = Imf::ZIPS_COMPRESSION;
    header.channels().insert("R", Imf::Channel(Imf::HALF));
    header.setType(Imf::DEEPSCANLINE);
    std::vector<uint32_t> counts(size_t(width) * height, 1);
    counts[heavy] = samples;
    // The heavy pixel's zeros from untouched anonymous pages: no memory of their own.
    const size_t bytes = size_t(samples) * 2;
    void* zeros = ::mmap(nullptr, bytes, PROT_READ, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (zeros == MAP_FAILED)
        throw std::runtime_error("cannot map " + std::to_string(bytes) + " bytes");
    static const uint16_t zero = 0;
    std::vector<const char*> pointers(counts.size(),
                                      reinterpret_cast<const char*>(&zero));
    pointers[heavy] = static_cast<const char*>(zeros);
    try {
        Imf::DeepScanLineOutputFile file(path.c_str(), header);
        Imf::DeepFrameBuffer fb;
        fb.insertSampleCountSlice(Imf::Slice(
            Imf::UINT, reinterpret_cast<char*>(counts.data()), 4, 4 * size_t(width)));
        fb.insert("R", Imf::DeepSlice(Imf::HALF, reinterpret_cast<char*>(pointers.data()),
                                      sizeof(char*), sizeof(char*) * size_t(width), 2));
        file.setFrameBuffer(fb);
        file.writePixels(height);
    } catch (...) {
        ::munmap(zeros, bytes);
        throw;
    }
    ::munmap(zeros, bytes);
}

void write_grid_glb(const fs::path& path, int n) {
    const size_t vertices = size_t(n) * size_t(n);
    const size_t triangles = 2 * size_t(n - 1) * size_t(n - 1);
    std::string bin(vertices * 24 + triangles * 12, '\0');
    char* p = bin.data();
    const auto put_float = [&](float v) {
        std::memcpy(p, &v, 4);
        p += 4;
    };
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            put_float(float(x) / float(n - 1) - 0.5f);
            put_float(float(y) / float(n - 1) - 0.5f);
            put_float(0.f);
        }
    for (size_t v = 0; v < vertices; ++v) {
        put_float(0.f);
        put_float(0.f);
        put_float(1.f);
    }
    for (int y = 0; y + 1 < n; ++y)
        for (int x = 0; x + 1 < n; ++x) {
            const uint32_t a = uint32_t(y * n + x), b = a + 1, c = a + uint32_t(n),
                           d = c + 1;
            for (uint32_t i : {a, b, d, a, d, c}) {
                std::memcpy(p, &i, 4);
                p += 4;
            }
        }
    const std::string nv = std::to_string(vertices), ni = std::to_string(3 * triangles),
                      vb = std::to_string(vertices * 12),
                      ib = std::to_string(triangles * 12);
    std::string json =
        R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1,2]}],)"
        R"("nodes":[{"mesh":0},{"camera":0,"translation":[0,0,2]},)"
        R"({"translation":[0,0,1],"extensions":{"KHR_lights_punctual":{"light":0}}}],)"
        R"("extensionsUsed":["KHR_lights_punctual"],)"
        R"("extensions":{"KHR_lights_punctual":{"lights":[{"type":"point","intensity":5}]}},)"
        R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"znear":0.01}}],)"
        R"("meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1},"indices":2}]}],)"
        R"("accessors":[)"
        R"({"bufferView":0,"componentType":5126,"count":)" +
        nv +
        R"(,"type":"VEC3","min":[-0.5,-0.5,0],"max":[0.5,0.5,0]},)"
        R"({"bufferView":1,"componentType":5126,"count":)" +
        nv +
        R"(,"type":"VEC3"},)"
        R"({"bufferView":2,"componentType":5125,"count":)" +
        ni +
        R"(,"type":"SCALAR"}],)"
        R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" +
        vb +
        "},"
        R"({"buffer":0,"byteOffset":)" +
        vb + R"(,"byteLength":)" + vb +
        "},"
        R"({"buffer":0,"byteOffset":)" +
        std::to_string(vertices * 24) + R"(,"byteLength":)" + ib +
        "}],"
        R"("buffers":[{"byteLength":)" +
        std::to_string(bin.size()) + "}]}";
    json.append((4 - json.size() % 4) % 4, ' ');
    std::string glb;
    const auto u32 = [&](size_t v) {
        for (int b = 0; b < 4; ++b)
            glb.push_back(char(uint32_t(v) >> (8 * b)));
    };
    glb += "glTF";
    u32(2);
    u32(12 + 8 + json.size() + 8 + bin.size());
    u32(json.size());
    glb += "JSON" + json;
    u32(bin.size());
    glb += std::string("BIN\0", 4);
    glb += bin;
    write_text(path, glb);
}

namespace {

uint32_t crc32(const std::string& data) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : data) {
        c ^= b;
        for (int k = 0; k < 8; ++k)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

std::string be32(uint32_t v) {
    return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
    return be32(uint32_t(data.size())) + type + data + be32(crc32(type + data));
}

} // namespace

void write_png_header(const fs::path& path, uint32_t width, uint32_t height) {
    std::string ihdr = be32(width) + be32(height);
    ihdr += std::string("\x08\x06\x00\x00\x00", 5); // 8-bit RGBA, deflate, no interlace
    // An empty zlib stream: the image data end at once.
    const std::string idat("\x78\x9c\x03\x00\x00\x00\x00\x01", 8);
    write_text(path, std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) +
                         png_chunk("IDAT", idat) + png_chunk("IEND", ""));
}

} // namespace pixent::test
