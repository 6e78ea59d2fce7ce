#include "tracer/flat_image.h"

#include "sampler/format/image_file.h"
#include "tracer/scene.h"

#include <Imath/half.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <ctime>
#include <filesystem>
#include <limits>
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

// OpenEXR's capDate ("YYYY:MM:DD hh:mm:ss", local time) and utcOffset (seconds, UTC
// minus local), of now
void stamp_date(OIIO::ImageSpec& spec) {
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char text[32];
    std::strftime(text, sizeof text, "%Y:%m:%d %H:%M:%S", &local);
    spec.attribute("DateTime", text);
    spec.attribute("utcOffset", float(-local.tm_gmtoff));
}

void describe(OIIO::ImageSpec& spec, const FlatImageInfo& info, size_t pixels) {
    using namespace flat_attribute;
    spec.attribute("Software", "pixent " PIXENT_VERSION);
    spec.attribute(kVersion, PIXENT_VERSION);
    stamp_date(spec);
    spec.attribute(deep_attribute::kScene, info.scene);
    spec.attribute(deep_attribute::kCamera, info.camera);
    spec.attribute("worldToCamera", OIIO::TypeMatrix44, &info.world_to_camera);
    spec.attribute("worldToNDC", OIIO::TypeMatrix44, &info.world_to_ndc);
    spec.attribute(kRays, std::to_string(info.rays));
    spec.attribute(kSppMean, pixels ? float(double(info.rays) / double(pixels)) : 0.0f);
    spec.attribute(kSppMin, int(info.spp_min));
    spec.attribute(kSppMax, int(info.spp_max));
    spec.attribute(kSeconds, float(info.seconds));
    if (info.passes > 0)
        spec.attribute(kPasses, info.passes);
    if (!info.criterion.empty())
        spec.attribute(kCriterion, info.criterion);
}

} // namespace

Expected<PendingOutput> write_flat_pixels_uncommitted(const std::string& path,
                                                      const Imath::Box2i& window,
                                                      int full_width, int full_height,
                                                      const std::vector<float>& pixels,
                                                      const FlatImageInfo& info) {
    using namespace OIIO;
    auto out = ImageOutput::create(path);
    if (!out)
        return Error{path + ": cannot write this image format (" + OIIO::geterror() +
                     ")"};
    const std::string format = out->format_name();
    const bool alpha = out->supports("alpha");
    out.reset();

    const int width = window.max.x - window.min.x + 1;
    const int height = window.max.y - window.min.y + 1;
    ImageSpec spec(width, height, kFlatChannelCount, TypeDesc::FLOAT);
    spec.x = window.min.x;
    spec.y = window.min.y;
    spec.full_x = 0;
    spec.full_y = 0;
    spec.full_width = full_width;
    spec.full_height = full_height;
    spec.channelnames.assign(kFlatChannelNames.begin(), kFlatChannelNames.end());
    spec.alpha_channel = int(FlatChannel::A);
    spec.z_channel = int(FlatChannel::Z);
    spec.attribute("DateTime", ""); // set below for EXR alone
    ImageBuf linear(spec, const_cast<float*>(pixels.data()));
    ImageBuf result;
    TypeDesc dtype = TypeDesc::FLOAT;
    // Formats that hold linear float data keep every channel; the others get sRGB bytes
    const bool hdr = format == "openexr" || format == "hdr";
    if (format == "openexr") {
        result.copy(linear);
        result.specmod().attribute("oiio:ColorSpace", "linear");
        describe(result.specmod(), info, size_t(width) * size_t(height));
    } else {
        const ImageBuf colour = ImageBufAlgo::channels(linear, hdr || !alpha ? 3 : 4, {});
        if (hdr)
            result.copy(colour);
        else if (!ImageBufAlgo::colorconvert(result, colour, "linear", "sRGB"))
            return Error{path +
                         ": colour conversion to sRGB failed: " + result.geterror()};
        if (!hdr)
            dtype = TypeDesc::UINT8;
    }
    const std::string tmp = temporary_path(path);
    auto remove_tmp = [tmp] {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
    };
    if (Status s = write_image_file(result, tmp, dtype); !s) {
        remove_tmp();
        return write_error(path, tmp, s.error());
    }
    return PendingOutput{path, [tmp, path] { return commit_temporary(tmp, path); },
                         remove_tmp};
}

OIIO::ImageBuf flat_colour(const std::string& path) {
    OIIO::ImageBuf rgb = OIIO::ImageBufAlgo::channels(OIIO::ImageBuf(path), 3, {});
    rgb.specmod().extra_attribs.clear(); // the picture carries no date: the same bytes
    return rgb;
}

} // namespace pixent
