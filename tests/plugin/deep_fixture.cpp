#include "tests/plugin/deep_fixture.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <filesystem>
#include <stdexcept>

namespace pixent::test {

DeepFixture reference_fixture() {
    DeepFixture f;
    f.width = 4;
    f.height = 2;
    f.pixels.resize(8);
    // (0,0): p = (1, 0) per channel, so CB_k = 1 - h(0) = 1 and c̄_k = 0.5 give
    // CB = Σ α_k · 1 · 0.5 / Σ α_k = 0.5 (eq. 16); equal g gives CgB = 1 - h(1/2) = 0.
    f.pixels[0] = {{1, 1, 1, 1, 1}, {0, 0, 0, 1, 1}};
    // (1,0): g = cos/d² = 1 and 1/4, p = (0.8, 0.2): CgB = 1 - h(0.2) (eq. 18);
    // pd = 1 - 1/2 (eq. 3).
    f.pixels[1] = {{0.5f, 0.5f, 0.5f, 1, 1}, {0.5f, 0.5f, 0.5f, 2, 1}};
    // (2,0): four equal values, H = log2 4 = 2 bits (eq. 6), Q = 1 (eq. 8).
    f.pixels[2] = std::vector<FixtureRay>(4, FixtureRay{0.25f, 0.5f, 0.75f, 1, 1});
    // (3,0): g = (1, 0): pmin = 0, CgB = 1 - h(0) = 1; a hit and a miss give pd = 1.
    f.pixels[3] = {{1, 0.5f, 0, 1, 1}, {0.2f, 0.2f, 0.2f, kMiss, 0}};
    // (0,1): empty. (1,1): a single ray.
    f.pixels[5] = {{0.3f, 0.6f, 0.9f, 2, 0.5f}};
    f.pixels[6] = {{0.9f, 0.1f, 0.4f, 1, 0.8f},
                   {0.2f, 0.7f, 0.4f, 1.5f, 0.3f},
                   {0.6f, 0.3f, 0.1f, 4, 1}};
    f.pixels[7] = {{0.8f, 0.1f, 0.4f, 1.5f, 0.5f}, {0.2f, 0.3f, 0.4f, 3, 1}};
    return f;
}

void write_deep_fixture(const std::string& path, const DeepFixture& fixture) {
    const int w = fixture.width, h = fixture.height;
    Imath::Box2i window({fixture.x_min, fixture.y_min},
                        {fixture.x_min + w - 1, fixture.y_min + h - 1});
    Imf::Header header(window, window);
    header.compression() = Imf::ZIPS_COMPRESSION;
    std::vector<std::string> names;
    if (fixture.colour)
        names.insert(names.end(), {"R", "G", "B", "A"});
    names.push_back("Z");
    if (fixture.geometry)
        names.insert(names.end(), {"distance", "N.X", "N.Y", "N.Z", "cos"});
    for (const std::string& name : names)
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));

    // Per channel, every pixel's samples front to back, and a pointer to each pixel's.
    const size_t npixels = size_t(w) * size_t(h);
    std::vector<unsigned int> counts(npixels);
    std::vector<std::vector<float>> values(names.size());
    std::vector<std::vector<float*>> pointers(names.size(),
                                              std::vector<float*>(npixels, nullptr));
    std::vector<size_t> first(npixels);
    for (size_t p = 0; p < npixels; ++p) {
        std::vector<FixtureRay> rays = fixture.pixels[p];
        std::stable_sort(rays.begin(), rays.end(),
                         [](const FixtureRay& a, const FixtureRay& b) {
                             return a.distance < b.distance;
                         });
        counts[p] = unsigned(rays.size());
        first[p] = values[0].size();
        const size_t n = rays.size();
        for (size_t i = 0; i < n; ++i) {
            const FixtureRay& ray = rays[i];
            const float alpha = 1.0f / float(n - i);
            const bool hit = ray.distance != kMiss;
            for (size_t c = 0; c < names.size(); ++c) {
                const std::string& name = names[c];
                float v = 0;
                if (name == "R")
                    v = ray.r * alpha;
                else if (name == "G")
                    v = ray.g * alpha;
                else if (name == "B")
                    v = ray.b * alpha;
                else if (name == "A")
                    v = alpha;
                else if (name == "Z" || name == "distance")
                    v = ray.distance;
                else if (name == "N.Z")
                    v = hit ? 1.0f : 0.0f;
                else if (name == "cos")
                    v = ray.cos;
                values[c].push_back(v);
            }
        }
    }
    Imf::DeepFrameBuffer frame;
    // The slices are addressed from the data window's origin.
    const ptrdiff_t origin = ptrdiff_t(fixture.x_min) + ptrdiff_t(fixture.y_min) * w;
    frame.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data() - origin),
                   sizeof(unsigned int), sizeof(unsigned int) * w));
    for (size_t c = 0; c < names.size(); ++c) {
        for (size_t p = 0; p < npixels; ++p)
            pointers[c][p] = counts[p] ? values[c].data() + first[p] : nullptr;
        frame.insert(names[c],
                     Imf::DeepSlice(Imf::FLOAT,
                                    reinterpret_cast<char*>(pointers[c].data() - origin),
                                    sizeof(float*), sizeof(float*) * w, sizeof(float)));
    }
    Imf::DeepScanLineOutputFile file(path.c_str(), header);
    file.setFrameBuffer(frame);
    file.writePixels(h);
}

void write_flat_exr(const std::string& path, int width, int height) {
    OIIO::ImageSpec spec(width, height, 4, OIIO::TypeFloat);
    std::vector<float> pixels(size_t(width) * height * 4, 0.5f);
    auto out = OIIO::ImageOutput::create(path);
    if (!out || !out->open(path, spec) ||
        !out->write_image(OIIO::TypeFloat, pixels.data()) || !out->close())
        throw std::runtime_error(path + ": cannot write the flat fixture");
}

void truncate_file(const std::string& path, double fraction) {
    const auto size = std::filesystem::file_size(path);
    std::filesystem::resize_file(path, uintmax_t(double(size) * fraction));
}

} // namespace pixent::test
