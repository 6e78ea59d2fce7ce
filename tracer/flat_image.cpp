#include "tracer/flat_image.h"

#include "sampler/format/image_file.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <system_error>

namespace pixent {

FlatImage::FlatImage(int width, int height)
    : FlatImage(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(width - 1, height - 1)), width,
                height) {}

FlatImage::FlatImage(const Imath::Box2i& window, int full_width, int full_height)
    : m_width(window.max.x - window.min.x + 1), m_height(window.max.y - window.min.y + 1),
      m_window(window), m_full_width(full_width), m_full_height(full_height),
      m_sum(size_t(m_width) * size_t(m_height) * 3, 0.0),
      m_count(size_t(m_width) * size_t(m_height), 0) {}

void FlatImage::add(const RowBlock& block) {
    for (int y = block.y_begin; y < block.y_end; ++y)
        for (int x = 0; x < block.width; ++x) {
            const size_t p = size_t(y) * size_t(m_width) + size_t(x);
            for (const RaySample* s = block.begin(x, y); s != block.end(x, y); ++s) {
                m_sum[3 * p] += s->radiance.x;
                m_sum[3 * p + 1] += s->radiance.y;
                m_sum[3 * p + 2] += s->radiance.z;
                ++m_count[p];
            }
        }
}

Imath::V3f FlatImage::mean(int x, int y) const {
    const size_t p = size_t(y) * size_t(m_width) + size_t(x);
    if (m_count[p] == 0)
        return Imath::V3f(0.0f);
    const double n = m_count[p];
    return Imath::V3f(float(m_sum[3 * p] / n), float(m_sum[3 * p + 1] / n),
                      float(m_sum[3 * p + 2] / n));
}

std::vector<float> FlatImage::pixels() const {
    std::vector<float> out(size_t(m_width) * size_t(m_height) * 3);
    for (int y = 0; y < m_height; ++y)
        for (int x = 0; x < m_width; ++x) {
            const Imath::V3f m = mean(x, y);
            const size_t p = size_t(y) * size_t(m_width) + size_t(x);
            out[3 * p] = m.x;
            out[3 * p + 1] = m.y;
            out[3 * p + 2] = m.z;
        }
    return out;
}

Expected<PendingOutput> write_flat_image_uncommitted(const std::string& path,
                                                     const FlatImage& image) {
    return write_rgb_image_uncommitted(path, image.window(), image.full_width(),
                                       image.full_height(), image.pixels());
}

Expected<PendingOutput> write_rgb_image_uncommitted(const std::string& path,
                                                    const Imath::Box2i& window,
                                                    int full_width, int full_height,
                                                    const std::vector<float>& pixels) {
    using namespace OIIO;
    auto out = ImageOutput::create(path);
    if (!out)
        return Error{path + ": cannot write this image format (" + OIIO::geterror() +
                     ")"};
    const std::string format = out->format_name();
    out.reset();

    ImageSpec spec(window.max.x - window.min.x + 1, window.max.y - window.min.y + 1, 3,
                   TypeDesc::FLOAT);
    spec.x = window.min.x;
    spec.y = window.min.y;
    spec.full_x = 0;
    spec.full_y = 0;
    spec.full_width = full_width;
    spec.full_height = full_height;
    spec.attribute("DateTime", ""); // none: the same inputs give the same bytes
    ImageBuf linear(spec, const_cast<float*>(pixels.data()));
    ImageBuf result;
    TypeDesc dtype = TypeDesc::FLOAT;
    // Formats that hold linear float data keep it; the others get sRGB bytes
    const bool hdr = format == "openexr" || format == "hdr";
    if (hdr) {
        result.copy(linear);
        result.specmod().attribute("oiio:ColorSpace", "linear");
    } else {
        if (!ImageBufAlgo::colorconvert(result, linear, "linear", "sRGB"))
            return Error{path +
                         ": colour conversion to sRGB failed: " + result.geterror()};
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

} // namespace pixent
