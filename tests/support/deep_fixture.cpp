#include "tests/support/deep_fixture.h"

#include <algorithm>
#include <filesystem>

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfDeepScanLineOutputPart.h>
#include <OpenEXR/ImfDeepTiledOutputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMultiPartOutputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfRgbaFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/ImfTileDescriptionAttribute.h>

#include <algorithm>
#include <memory>
#include <random>

namespace pixent::test {

namespace {

float round_to(Imf::PixelType type, float v) {
    return type == Imf::HALF ? float(half(v)) : v;
}

// One channel of the file: its name, type and where its value sits in a StoredRay.
struct FixtureChannel {
    const char* name;
    Imf::PixelType type;
    float StoredRay::*value;
};

std::vector<FixtureChannel> file_channels(const FixtureOptions& o) {
    std::vector<FixtureChannel> list;
    if (o.colour) {
        list.push_back({"R", o.value_type, &StoredRay::R});
        list.push_back({"G", o.value_type, &StoredRay::G});
        list.push_back({"B", o.value_type, &StoredRay::B});
    }
    if (o.alpha)
        list.push_back({"A", o.value_type, &StoredRay::A});
    if (o.z)
        list.push_back({"Z", o.value_type, &StoredRay::Z});
    if (o.distance)
        list.push_back({"distance", o.value_type, &StoredRay::distance});
    if (o.normals) {
        list.push_back({"N.X", o.normal_type, &StoredRay::nx});
        list.push_back({"N.Y", o.normal_type, &StoredRay::ny});
        list.push_back({"N.Z", o.normal_type, &StoredRay::nz});
    }
    if (o.cos)
        list.push_back({"cos", o.normal_type, &StoredRay::cos});
    if (o.albedo) {
        list.push_back({"albedo.R", o.normal_type, &StoredRay::ar});
        list.push_back({"albedo.G", o.normal_type, &StoredRay::ag});
        list.push_back({"albedo.B", o.normal_type, &StoredRay::ab});
    }
    return list;
}

// The samples of a strip of rows, one array per channel in its own type, and the
// per-pixel pointers into them that a DeepFrameBuffer wants.
struct Strip {
    std::vector<unsigned int> counts;
    std::vector<std::vector<float>> floats;
    std::vector<std::vector<half>> halves;
    std::vector<std::vector<char*>> pointers;
};

// Fills rows [y0, y1) and returns a frame buffer addressing them.
Imf::DeepFrameBuffer fill_strip(Strip& strip, int y0, int y1, const FixtureOptions& o,
                                const std::vector<FixtureChannel>& channels,
                                const PixelRays& source) {
    const Imath::Box2i& w = o.data_window;
    const int width = w.max.x - w.min.x + 1;
    const size_t pixels = size_t(y1 - y0) * size_t(width);
    strip.counts.assign(pixels, 0);
    strip.floats.assign(channels.size(), {});
    strip.halves.assign(channels.size(), {});
    strip.pointers.assign(channels.size(), std::vector<char*>(pixels, nullptr));

    std::vector<size_t> first(pixels + 1, 0);
    std::vector<FixtureRay> rays;
    std::vector<StoredRay> stored;
    for (int y = y0; y < y1; ++y) {
        for (int x = w.min.x; x <= w.max.x; ++x) {
            const size_t p = size_t(y - y0) * width + (x - w.min.x);
            rays.clear();
            source(x, y, rays);
            const int n = int(rays.size());
            strip.counts[p] = unsigned(n);
            first[p] = stored.size();
            for (int i = 0; i < n; ++i)
                stored.push_back(stored_ray(rays[i], i, n, o));
        }
    }
    first[pixels] = stored.size();

    for (size_t c = 0; c < channels.size(); ++c) {
        const bool is_half = channels[c].type == Imf::HALF;
        if (is_half)
            strip.halves[c].resize(std::max<size_t>(stored.size(), 1));
        else
            strip.floats[c].resize(std::max<size_t>(stored.size(), 1));
        for (size_t s = 0; s < stored.size(); ++s) {
            const float v = stored[s].*channels[c].value;
            if (is_half)
                strip.halves[c][s] = half(v);
            else
                strip.floats[c][s] = v;
        }
        char* base = is_half ? reinterpret_cast<char*>(strip.halves[c].data())
                             : reinterpret_cast<char*>(strip.floats[c].data());
        const size_t size = is_half ? sizeof(half) : sizeof(float);
        for (size_t p = 0; p < pixels; ++p)
            strip.pointers[c][p] = base + first[p] * size;
    }

    // Slices address pixel (x, y) at base + x * xstride + y * ystride.
    const ptrdiff_t origin = ptrdiff_t(w.min.x) + ptrdiff_t(y0) * width;
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(strip.counts.data() - origin),
                   sizeof(unsigned int), sizeof(unsigned int) * width));
    for (size_t c = 0; c < channels.size(); ++c) {
        const size_t size = channels[c].type == Imf::HALF ? sizeof(half) : sizeof(float);
        fb.insert(
            channels[c].name,
            Imf::DeepSlice(channels[c].type,
                           reinterpret_cast<char*>(strip.pointers[c].data() - origin),
                           sizeof(char*), sizeof(char*) * width, size));
    }
    return fb;
}

} // namespace

FixtureRay fixture_ray(float r, float g, float b, float distance, float cos) {
    FixtureRay ray;
    ray.r = r;
    ray.g = g;
    ray.b = b;
    ray.z = ray.distance = distance;
    ray.nz = distance != kMiss ? 1.f : 0.f;
    ray.cos = cos;
    return ray;
}

StoredRay stored_ray(const FixtureRay& ray, int i, int n, const FixtureOptions& o) {
    StoredRay s;
    const float a = 1.f / float(n - i);
    const float premultiply = o.alpha ? a : 1.f;
    const Imf::PixelType vt = o.value_type, nt = o.normal_type;
    if (o.colour) {
        s.R = round_to(vt, ray.r * premultiply);
        s.G = round_to(vt, ray.g * premultiply);
        s.B = round_to(vt, ray.b * premultiply);
    }
    if (o.alpha)
        s.A = round_to(vt, a);
    if (o.z)
        s.Z = round_to(vt, ray.z);
    if (o.distance)
        s.distance = round_to(vt, ray.distance);
    if (o.normals) {
        s.nx = round_to(nt, ray.nx);
        s.ny = round_to(nt, ray.ny);
        s.nz = round_to(nt, ray.nz);
    }
    if (o.cos)
        s.cos = round_to(nt, ray.cos);
    if (o.albedo) {
        s.ar = round_to(nt, ray.ar);
        s.ag = round_to(nt, ray.ag);
        s.ab = round_to(nt, ray.ab);
    }
    return s;
}

std::vector<Ray> cleaned_rays(const std::vector<FixtureRay>& rays,
                              const FixtureOptions& o, CleaningCounts* counts) {
    CleaningCounts local;
    CleaningCounts& c = counts ? *counts : local;
    std::vector<Ray> out;
    const int n = int(rays.size());
    for (int i = 0; i < n; ++i) {
        const StoredRay s = stored_ray(rays[i], i, n, o);
        const float d = o.distance ? s.distance : o.z ? s.Z : INFINITY;
        out.push_back(clean_ray(s.R, s.G, s.B, s.A, o.alpha, d, o.cos ? s.cos : 0.f, c));
    }
    return out;
}

void write_deep_fixture(const std::string& path, const FixtureOptions& o,
                        const PixelRays& source) {
    const Imath::Box2i& w = o.data_window;
    Imf::Header header(w, w);
    header.compression() = o.compression;
    const std::vector<FixtureChannel> channels = file_channels(o);
    for (const FixtureChannel& c : channels)
        header.channels().insert(c.name, Imf::Channel(c.type));
    if (o.spp_attribute)
        header.insert("pixent:spp", Imf::IntAttribute(*o.spp_attribute));
    Strip strip;
    if (o.tiled) {
        header.setType(Imf::DEEPTILE);
        header.setTileDescription(Imf::TileDescription(
            unsigned(o.tile_width), unsigned(o.tile_height), Imf::ONE_LEVEL));
        Imf::DeepTiledOutputFile file(path.c_str(), header, Imf::globalThreadCount());
        for (int ty = 0; ty < file.numYTiles(0); ++ty) {
            const int y0 = w.min.y + ty * o.tile_height;
            const int y1 = std::min(y0 + o.tile_height, w.max.y + 1);
            file.setFrameBuffer(fill_strip(strip, y0, y1, o, channels, source));
            file.writeTiles(0, file.numXTiles(0) - 1, ty, ty);
        }
    } else {
        header.setType(Imf::DEEPSCANLINE);
        Imf::DeepScanLineOutputFile file(path.c_str(), header, Imf::globalThreadCount());
        // Strips of whole compressed blocks (ZIP: 16 rows).
        const int rows = 64;
        for (int y0 = w.min.y; y0 <= w.max.y; y0 += rows) {
            const int y1 = std::min(y0 + rows, w.max.y + 1);
            file.setFrameBuffer(fill_strip(strip, y0, y1, o, channels, source));
            file.writePixels(y1 - y0);
        }
    }
}

void write_multipart_deep_fixture(
    const std::string& path, const FixtureOptions& o,
    const std::vector<FixturePart>& parts,
    const std::vector<std::pair<std::string, std::string>>& strings) {
    const Imath::Box2i& w = o.data_window;
    const std::vector<FixtureChannel> channels = file_channels(o);
    std::vector<Imf::Header> headers;
    for (const FixturePart& part : parts) {
        Imf::Header header(w, w);
        header.compression() = o.compression;
        for (const FixtureChannel& c : channels)
            header.channels().insert(c.name, Imf::Channel(c.type));
        if (o.spp_attribute)
            header.insert("pixent:spp", Imf::IntAttribute(*o.spp_attribute));
        header.setType(Imf::DEEPSCANLINE);
        header.setName(part.name);
        if (!part.view.empty())
            header.setView(part.view);
        for (const auto& [name, value] : strings)
            header.insert(name, Imf::StringAttribute(value));
        headers.push_back(std::move(header));
    }
    Imf::MultiPartOutputFile file(path.c_str(), headers.data(), int(headers.size()));
    Strip strip;
    for (size_t i = 0; i < parts.size(); ++i) {
        Imf::DeepScanLineOutputPart out(file, int(i));
        const int rows = 64;
        for (int y0 = w.min.y; y0 <= w.max.y; y0 += rows) {
            const int y1 = std::min(y0 + rows, w.max.y + 1);
            out.setFrameBuffer(fill_strip(strip, y0, y1, o, channels, parts[i].rays));
            out.writePixels(y1 - y0);
        }
    }
}

void write_two_view_fixture(const std::string& path) {
    FixtureOptions options;
    options.data_window = Imath::Box2i({0, 0}, {7, 5});
    const FixtureImage left = random_image(options.data_window, 11, 6);
    const FixtureImage right = random_image(options.data_window, 12, 6);
    write_multipart_deep_fixture(
        path, options,
        {{"left", "left", left.source()}, {"right", "right", right.source()}},
        {{"owner", "pixent tests"}, {"comments", "two views"}});
}

PixelRays FixtureImage::source() const {
    return [this](int x, int y, std::vector<FixtureRay>& rays) { rays = at(x, y); };
}

FixtureImage random_image(const Imath::Box2i& window, uint32_t seed,
                          const std::function<int(size_t)>& counts) {
    FixtureImage image;
    image.data_window = window;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> unit(0.f, 1.f);
    std::normal_distribution<float> gauss(0.f, 1.f);
    const size_t pixels = size_t(image.width()) * size_t(image.height());
    image.pixels.resize(pixels);
    for (size_t p = 0; p < pixels; ++p) {
        const int n = counts(p);
        // Some pixels are all black or all misses: the S = 0 and no-hit cases.
        const bool black = p % 7 == 3;
        const bool sky = p % 11 == 5;
        std::vector<FixtureRay>& rays = image.pixels[p];
        for (int i = 0; i < n; ++i) {
            FixtureRay ray;
            const bool miss = sky || unit(rng) < 0.2f;
            if (!miss) {
                ray.distance = 0.5f + 19.5f * unit(rng);
                ray.z = ray.distance * (0.6f + 0.4f * unit(rng));
                float nx = gauss(rng), ny = gauss(rng), nz = gauss(rng);
                const float len = std::sqrt(nx * nx + ny * ny + nz * nz) + 1e-6f;
                ray.nx = nx / len;
                ray.ny = ny / len;
                ray.nz = nz / len;
                ray.cos = unit(rng);
                ray.ar = ray.cos; // from the draws above, so as not to change the others
                ray.ag = 1 - ray.cos;
                ray.ab = 0.5f;
            }
            if (!black && unit(rng) >= 0.1f) {
                // Now and then a ray far brighter than 1, as a light seen directly.
                const float scale = unit(rng) < 0.1f ? 10.f : 2.f;
                ray.r = scale * unit(rng);
                ray.g = scale * unit(rng);
                ray.b = scale * unit(rng);
            }
            rays.push_back(ray);
        }
        std::stable_sort(
            rays.begin(), rays.end(),
            [](const FixtureRay& a, const FixtureRay& b) { return a.z < b.z; });
    }
    return image;
}

FixtureImage random_image(const Imath::Box2i& window, uint32_t seed, int max_count) {
    return random_image(window, seed,
                        [max_count](size_t p) { return int(p % (max_count + 1)); });
}

void write_flat_exr(const std::string& path, int width, int height) {
    std::vector<Imf::Rgba> pixels(size_t(width) * height,
                                  Imf::Rgba(0.5f, 0.25f, 0.125f, 1.f));
    Imf::RgbaOutputFile file(path.c_str(), width, height, Imf::WRITE_RGBA);
    file.setFrameBuffer(pixels.data(), 1, size_t(width));
    file.writePixels(height);
}

DeepFixture deep_fixture(const Imath::Box2i& window) {
    DeepFixture f;
    f.image.data_window = window;
    f.image.pixels.resize(size_t(f.image.width()) * size_t(f.image.height()));
    f.options.data_window = window;
    f.options.value_type = Imf::FLOAT;
    f.options.normal_type = Imf::FLOAT;
    f.options.compression = Imf::ZIPS_COMPRESSION;
    f.options.spp_attribute.reset();
    return f;
}

DeepFixture reference_fixture() {
    DeepFixture f = deep_fixture({{0, 0}, {3, 1}});
    std::vector<std::vector<FixtureRay>>& p = f.image.pixels;
    const auto ray = fixture_ray;
    // (0,0): p = (1, 0) per channel, so CB_k = 1 - h(0) = 1 and c̄_k = 0.5 give
    // CB = Σ α_k · 1 · 0.5 / Σ α_k = 0.5 (eq. 16); equal g gives CgB = 1 - h(1/2) = 0.
    p[0] = {ray(1, 1, 1, 1, 1), ray(0, 0, 0, 1, 1)};
    // (1,0): g = cos/d² = 1 and 1/4, p = (0.8, 0.2): CgB = 1 - h(0.2) (eq. 18);
    // pd = 1 - 1/2 (eq. 3).
    p[1] = {ray(0.5f, 0.5f, 0.5f, 1, 1), ray(0.5f, 0.5f, 0.5f, 2, 1)};
    // (2,0): four equal values, H = log2 4 = 2 bits (eq. 6), Q = 1 (eq. 8).
    p[2] = std::vector<FixtureRay>(4, ray(0.25f, 0.5f, 0.75f, 1, 1));
    // (3,0): g = (1, 0): pmin = 0, CgB = 1 - h(0) = 1; a hit and a miss give pd = 1.
    p[3] = {ray(1, 0.5f, 0, 1, 1), ray(0.2f, 0.2f, 0.2f, kMiss, 0)};
    // (0,1): empty. (1,1): a single ray.
    p[5] = {ray(0.3f, 0.6f, 0.9f, 2, 0.5f)};
    p[6] = {ray(0.9f, 0.1f, 0.4f, 1, 0.8f), ray(0.2f, 0.7f, 0.4f, 1.5f, 0.3f),
            ray(0.6f, 0.3f, 0.1f, 4, 1)};
    p[7] = {ray(0.8f, 0.1f, 0.4f, 1.5f, 0.5f), ray(0.2f, 0.3f, 0.4f, 3, 1)};
    return f;
}

void write_deep_fixture(const std::string& path, const DeepFixture& fixture) {
    FixtureImage sorted = fixture.image;
    for (std::vector<FixtureRay>& rays : sorted.pixels)
        std::stable_sort(rays.begin(), rays.end(),
                         [](const FixtureRay& a, const FixtureRay& b) {
                             return a.distance < b.distance;
                         });
    write_deep_fixture(path, fixture.options, sorted.source());
}

void write_tiny_deep(const std::string& path, int width, int height) {
    FixtureOptions o;
    o.data_window = {{0, 0}, {width - 1, height - 1}};
    o.value_type = Imf::FLOAT;
    o.compression = Imf::NO_COMPRESSION;
    o.distance = o.normals = o.cos = false;
    o.spp_attribute.reset();
    FixtureRay ray;
    ray.r = ray.g = ray.b = ray.z = 0.5f;
    write_deep_fixture(
        path, o, [&](int, int, std::vector<FixtureRay>& rays) { rays.assign(1, ray); });
}

void truncate_file(const std::string& path, double fraction) {
    const auto size = std::filesystem::file_size(path);
    std::filesystem::resize_file(path, uintmax_t(double(size) * fraction));
}

} // namespace pixent::test
