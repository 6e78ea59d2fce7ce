#include "sampler/format/spp_map.h"

#include "sampler/core/output_file.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/maps_file.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <cmath>

namespace pixent {

Status write_spp_map(const std::string& path, const Imath::Box2i& w,
                     std::span<const uint32_t> target, const SppMapInfo& info) {
    auto file = write_spp_map_uncommitted(path, w, target, info);
    if (!file)
        return Error{file.error()};
    return (*file)->commit();
}

Expected<std::unique_ptr<FloatExrStream>>
write_spp_map_uncommitted(const std::string& path, const Imath::Box2i& w,
                          std::span<const uint32_t> target, const SppMapInfo& info) {
    FloatExrSpec spec(w, w, {kSppMapChannel}, Imf::ZIP_COMPRESSION);
    Imf::Header& h = spec.header;
    namespace a = spp_map_attribute;
    h.insert(a::kCriterion, Imf::StringAttribute(info.criterion));
    h.insert(a::kSource, Imf::StringAttribute(info.source));
    h.insert(a::kBudget, Imf::FloatAttribute(float(info.budget)));
    h.insert(a::kMaxSpp, Imf::IntAttribute(int(info.max_spp)));
    h.insert(a::kExtra, Imf::StringAttribute(std::to_string(info.given)));
    return write_float_exr_uncommitted(
        path, spec, [&](int y0, int y1, std::span<float> out) {
            const size_t first = size_t(y0 - w.min.y) * size_t(spec.width());
            std::copy_n(target.begin() + ptrdiff_t(first),
                        size_t(y1 - y0) * size_t(spec.width()), out.begin());
            return Status();
        });
}

Expected<SppMap> read_spp_map(const std::string& path, uint64_t max_memory,
                              uint32_t max_spp) {
    if (Status s = check_exr_headers(path, max_memory); !s)
        return Error{s.error()};
    auto fail = [&](std::string what) -> Error {
        std::replace(what.begin(), what.end(), '\n', ' ');
        return Error{path + ": " + what};
    };
    SppMap map;
    // A UINT channel is read as it is: through float, 4294967295 would become 2^32.
    bool is_uint = false;
    std::vector<float> values;
    uint64_t width = 0;
    try {
        Imf::InputFile in(path.c_str(), Imf::globalThreadCount());
        const Imf::Header& header = in.header();
        if (header.hasType() && Imf::isDeepData(header.type()))
            return fail("a deep image, not a sample-count map");
        if (is_maps_header(header))
            return fail("not a sample-count map (it is a maps file: give spp.exr)");
        const Imf::Channel* channel = header.channels().findChannel(kSppMapChannel);
        if (!channel)
            return fail("not a sample-count map (no spp channel)");
        is_uint = channel->type == Imf::UINT;
        const Imath::Box2i& w = header.dataWindow();
        width = uint64_t(int64_t(w.max.x) - w.min.x + 1);
        const uint64_t height = uint64_t(int64_t(w.max.y) - w.min.y + 1);
        // The float read and the counts: 8 bytes a pixel.
        if (max_memory && width * height > max_memory / 8)
            return fail("map of " + std::to_string(width) + "x" + std::to_string(height) +
                        " pixels needs more memory than the limit allows");
        map.data_window = w;
        map.spp.resize(size_t(width * height));
        if (!is_uint)
            values.resize(size_t(width * height));
        char* base = is_uint ? reinterpret_cast<char*>(map.spp.data())
                             : reinterpret_cast<char*>(values.data());
        // Pixel (x, y) at base + x * 4 + y * 4 * width: the base is offset by the origin.
        const ptrdiff_t origin =
            ptrdiff_t(w.min.x) + ptrdiff_t(w.min.y) * ptrdiff_t(width);
        Imf::FrameBuffer fb;
        fb.insert(kSppMapChannel,
                  Imf::Slice(is_uint ? Imf::UINT : Imf::FLOAT,
                             base - origin * ptrdiff_t(sizeof(float)), sizeof(float),
                             sizeof(float) * size_t(width)));
        in.setFrameBuffer(fb);
        in.readPixels(w.min.y, w.max.y);
    } catch (const std::exception& e) {
        return fail(e.what());
    }
    auto pixel = [&](size_t i) {
        const Imath::V2i& o = map.data_window.min;
        return "(" + std::to_string(int64_t(i % width) + o.x) + ", " +
               std::to_string(int64_t(i / width) + o.y) + ")";
    };
    for (size_t i = 0; i < map.spp.size(); ++i) {
        if (!is_uint) {
            const float v = values[i];
            if (!std::isfinite(v) || v < 0 || v != std::floor(v) || v >= 4294967296.f)
                return fail("spp value " + std::to_string(v) + " at pixel " + pixel(i) +
                            " is not a ray count");
            map.spp[i] = uint32_t(v);
        }
        if (map.spp[i] > max_spp)
            return fail("spp value " + std::to_string(map.spp[i]) + " at pixel " +
                        pixel(i) + " is more than --max-spp " + std::to_string(max_spp));
    }
    return map;
}

} // namespace pixent
