#include "tracer/flat_image.h"

#include "sampler/format/exr_output.h"
#include "sampler/images/images_loader.h"
#include "tracer/scene.h"

#include <Imath/half.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <limits>
#include <memory>
#include <system_error>

namespace pixent {

FlatImage::FlatImage(int width, int height)
    : FlatImage(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(width - 1, height - 1)), width,
                height) {}

FlatImage::FlatImage(const Imath::Box2i& window, int full_width, int full_height)
    : m_width(window.max.x - window.min.x + 1), m_height(window.max.y - window.min.y + 1),
      m_window(window), m_full_width(full_width), m_full_height(full_height),
      m_sum(size_t(m_width) * size_t(m_height) * kSums, 0.0),
      m_count(size_t(m_width) * size_t(m_height), 0),
      m_hits(size_t(m_width) * size_t(m_height), 0) {}

void FlatImage::add(const RowBlock& block) {
    // The albedo and the normal as the deep file holds them (HALF), so that a resumed
    // pass sums the same values as one pass of the same rays
    auto as_half = [](float v) { return float(half(v)); };
    for (int y = block.y_begin; y < block.y_end; ++y)
        for (int x = 0; x < block.width; ++x) {
            const size_t p = size_t(y) * size_t(m_width) + size_t(x);
            double* sum = m_sum.data() + kSums * p;
            for (const RaySample* s = block.begin(x, y); s != block.end(x, y); ++s) {
                sum[0] += s->radiance.x;
                sum[1] += s->radiance.y;
                sum[2] += s->radiance.z;
                ++m_count[p];
                if (!std::isfinite(s->distance))
                    continue;
                ++m_hits[p];
                sum[3] += s->z;
                sum[4] += as_half(s->albedo.x);
                sum[5] += as_half(s->albedo.y);
                sum[6] += as_half(s->albedo.z);
                sum[7] += as_half(s->normal.x);
                sum[8] += as_half(s->normal.y);
                sum[9] += as_half(s->normal.z);
            }
        }
}

Imath::V3f FlatImage::mean(int x, int y) const {
    const size_t p = size_t(y) * size_t(m_width) + size_t(x);
    if (m_count[p] == 0)
        return Imath::V3f(0.0f);
    const double n = m_count[p];
    const double* sum = m_sum.data() + kSums * p;
    return Imath::V3f(float(sum[0] / n), float(sum[1] / n), float(sum[2] / n));
}

double FlatImage::mean_luminance() const {
    double sum = 0;
    for (int y = 0; y < m_height; ++y)
        for (int x = 0; x < m_width; ++x) {
            const Imath::V3f m = mean(x, y);
            sum += double(kLuminanceWeights.dot(m));
        }
    return m_count.empty() ? 0 : sum / double(m_count.size());
}

std::vector<float> FlatImage::pixels() const {
    constexpr float kInf = std::numeric_limits<float>::infinity();
    std::vector<float> out(size_t(m_width) * size_t(m_height) * kFlatChannelCount, 0.0f);
    for (size_t p = 0; p < m_count.size(); ++p) {
        float* o = out.data() + kFlatChannelCount * p;
        const double* sum = m_sum.data() + kSums * p;
        // Misses count as 0 in the means over all n rays, Z is the mean over the hits
        const double n = m_count[p], hits = m_hits[p];
        o[int(FlatChannel::Z)] = hits > 0 ? float(sum[3] / hits) : kInf;
        if (n == 0)
            continue;
        for (int c = 0; c < 3; ++c) {
            o[int(FlatChannel::R) + c] = float(sum[c] / n);
            o[int(FlatChannel::AlbedoR) + c] = float(sum[4 + c] / n);
            o[int(FlatChannel::NX) + c] = float(sum[7 + c] / n);
        }
        o[int(FlatChannel::A)] = float(hits / n);
    }
    return out;
}

void FlatImage::count_rays(FlatImageInfo& info) const {
    info.rays = 0;
    info.spp_min = m_count.empty() ? 0 : m_count[0];
    info.spp_max = 0;
    for (uint32_t n : m_count) {
        info.rays += n;
        info.spp_min = std::min(info.spp_min, n);
        info.spp_max = std::max(info.spp_max, n);
    }
}

Expected<PendingOutput> write_flat_image_uncommitted(const std::string& path,
                                                     const FlatImage& image,
                                                     const FlatImageInfo& info) {
    FlatImageInfo counted = info;
    image.count_rays(counted);
    return write_flat_pixels_uncommitted(path, image.window(), image.full_width(),
                                         image.full_height(), image.pixels(), counted);
}

namespace {

// The names OpenImageIO's OpenEXR writer takes, which the flat image is written with
// through OpenEXR itself
bool is_exr_name(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext)
        c = char(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".exr" || ext == ".sxr" || ext == ".mxr";
}

// OpenEXR's capDate ("YYYY:MM:DD hh:mm:ss", local time) and utcOffset (seconds, UTC
// minus local), of now
void stamp_date(Imf::Header& header) {
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char text[32];
    std::strftime(text, sizeof text, "%Y:%m:%d %H:%M:%S", &local);
    header.insert("capDate", Imf::StringAttribute(text));
    header.insert("utcOffset", Imf::FloatAttribute(float(-local.tm_gmtoff)));
}

void describe(Imf::Header& header, const FlatImageInfo& info, size_t pixels) {
    using namespace flat_attribute;
    using Imf::FloatAttribute, Imf::IntAttribute, Imf::StringAttribute;
    header.insert("Software", StringAttribute("pixent " PIXENT_VERSION));
    header.insert(kVersion, StringAttribute(PIXENT_VERSION));
    stamp_date(header);
    header.insert(deep_attribute::kScene, StringAttribute(info.scene));
    header.insert(deep_attribute::kCamera, StringAttribute(info.camera));
    header.insert("worldToCamera", Imf::M44fAttribute(info.world_to_camera));
    header.insert("worldToNDC", Imf::M44fAttribute(info.world_to_ndc));
    header.insert(kRays, StringAttribute(std::to_string(info.rays)));
    header.insert(
        kSppMean,
        FloatAttribute(pixels ? float(double(info.rays) / double(pixels)) : 0.0f));
    header.insert(kSppMin, IntAttribute(int(info.spp_min)));
    header.insert(kSppMax, IntAttribute(int(info.spp_max)));
    header.insert(kSeconds, FloatAttribute(float(info.seconds)));
    if (info.passes > 0)
        header.insert(kPasses, IntAttribute(info.passes));
    if (!info.criterion.empty())
        header.insert(kCriterion, StringAttribute(info.criterion));
}

// The flat image as OpenEXR: every channel in float, ZIP, `info` in the header
Expected<PendingOutput> write_flat_exr(const std::string& path,
                                       const Imath::Box2i& window, int full_width,
                                       int full_height, const std::vector<float>& pixels,
                                       const FlatImageInfo& info) {
    const Imath::Box2i display(Imath::V2i(0, 0),
                               Imath::V2i(full_width - 1, full_height - 1));
    FloatExrSpec spec(
        window, display,
        std::vector<std::string>(kFlatChannelNames.begin(), kFlatChannelNames.end()),
        Imf::ZIP_COMPRESSION);
    describe(spec.header, info, size_t(spec.width()) * size_t(spec.height()));
    const size_t row = size_t(spec.width()) * kFlatChannelCount;
    const int y0 = window.min.y;
    auto stream = write_float_exr_uncommitted(
        path, spec, [&](int y, int y1, std::span<float> out) -> Status {
            std::copy_n(pixels.begin() + ptrdiff_t(size_t(y - y0) * row),
                        size_t(y1 - y) * row, out.begin());
            return {};
        });
    if (!stream)
        return Error{stream.error()};
    std::shared_ptr<FloatExrStream> file(std::move(*stream));
    return PendingOutput{path, [file] { return file->commit(); },
                         [file]() mutable { file.reset(); }};
}

// The flat image as a picture, through the images module
Expected<PendingOutput> write_flat_picture(const std::string& path,
                                           const Imath::Box2i& window, int full_width,
                                           int full_height,
                                           const std::vector<float>& pixels) {
    auto module = images_module();
    if (!module)
        return Error{path + ": cannot write it: " + module.error()};
    FloatPicture picture;
    picture.pixels = pixels;
    picture.channels.assign(kFlatChannelNames.begin(), kFlatChannelNames.end());
    picture.alpha = int(FlatChannel::A);
    picture.z = int(FlatChannel::Z);
    picture.window = window;
    picture.full_width = full_width;
    picture.full_height = full_height;
    const std::string tmp = temporary_path(path);
    if (!(*module)->writes_image(tmp))
        return Error{path + ": cannot write this image format (OpenImageIO has no writer "
                            "for it)"};
    auto remove_tmp = [tmp] {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
    };
    if (Status s = (*module)->write_picture(tmp, picture); !s) {
        remove_tmp();
        return write_error(path, tmp, s.error());
    }
    return PendingOutput{path, [tmp, path] { return commit_temporary(tmp, path); },
                         remove_tmp};
}

} // namespace

Expected<PendingOutput> write_flat_pixels_uncommitted(const std::string& path,
                                                      const Imath::Box2i& window,
                                                      int full_width, int full_height,
                                                      const std::vector<float>& pixels,
                                                      const FlatImageInfo& info) {
    if (is_exr_name(path))
        return write_flat_exr(path, window, full_width, full_height, pixels, info);
    return write_flat_picture(path, window, full_width, full_height, pixels);
}

bool writes_picture(const std::string& path) {
    return !is_exr_name(path);
}

} // namespace pixent
