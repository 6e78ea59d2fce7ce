#include "sampler/allocation.h"

#include "sampler/deep_reader.h"
#include "sampler/exr_output.h"
#include "sampler/output_file.h"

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
#include <numeric>

namespace pixent {

Status AllocationOptions::validate() const {
    if (!(budget >= 0) || !std::isfinite(budget))
        return Error{"budget must be a non-negative number of rays, not " +
                     std::to_string(budget)};
    if (max_spp < 1)
        return Error{"max-spp must be at least 1"};
    return {};
}

// Share the extra rays out by the map, capping pixels at max_spp and giving what a
// cap refuses to the others in proportion (CONTRACT section 5).
Allocation allocate(std::span<const float> map, std::span<const uint32_t> counts,
                    const AllocationOptions& options) {
    const size_t P = counts.size();
    Allocation result;
    result.target.assign(counts.begin(), counts.end());
    result.requested = options.extra ? *options.extra
                                     : uint64_t(std::llround(options.budget * double(P)));
    if (P == 0 || result.requested == 0)
        return result;

    auto weight = [&](size_t i) {
        const double m = i < map.size() ? double(map[i]) : 0.0;
        return std::isfinite(m) && m > 0 ? m : 0.0;
    };
    auto room = [&](size_t i) {
        return counts[i] >= options.max_spp ? 0.0 : double(options.max_spp - counts[i]);
    };

    // Exact (real) shares, found by repeated capping: a pixel whose share would pass
    // its cap is fixed at the cap, and the rest is shared again among the others.
    std::vector<double> share(P, 0.0);
    std::vector<char> capped(P, 0);
    for (size_t i = 0; i < P; ++i)
        capped[i] = room(i) <= 0;
    double remaining = double(result.requested);
    for (;;) {
        double total = 0;
        size_t open = 0;
        for (size_t i = 0; i < P; ++i) {
            if (capped[i])
                continue;
            total += weight(i);
            ++open;
        }
        if (open == 0)
            break;
        const bool uniform = !(total > 0);
        bool changed = false;
        for (size_t i = 0; i < P; ++i) {
            if (capped[i])
                continue;
            const double s =
                remaining * (uniform ? 1.0 / double(open) : weight(i) / total);
            if (s >= room(i)) {
                capped[i] = 1;
                share[i] = room(i);
                remaining -= room(i);
                changed = true;
            }
        }
        if (!changed) {
            for (size_t i = 0; i < P; ++i)
                if (!capped[i])
                    share[i] =
                        remaining * (uniform ? 1.0 / double(open) : weight(i) / total);
            remaining = 0;
            break;
        }
        if (remaining <= 0)
            break;
    }

    // Round by largest remainders: floors first, then one more ray to the pixels
    // with the largest fractional parts (ties to the lower index) until the sum is
    // exact, so each count is within one ray of its share.
    std::vector<uint64_t> extra(P);
    uint64_t given = 0;
    for (size_t i = 0; i < P; ++i) {
        extra[i] = uint64_t(std::floor(share[i]));
        given += extra[i];
    }
    uint64_t goal = result.requested;
    double capacity = 0;
    for (size_t i = 0; i < P; ++i)
        capacity += room(i);
    if (double(goal) > capacity)
        goal = uint64_t(capacity);
    if (given < goal) {
        // A selection, not a sort: the pixels with room and the largest fractional
        // parts (ties to the lower index) take one more ray each.
        std::vector<std::pair<double, size_t>> order;
        order.reserve(P);
        for (size_t i = 0; i < P; ++i)
            if (double(extra[i]) + 1 <= room(i))
                order.emplace_back(share[i] - double(extra[i]), i);
        const size_t take = size_t(std::min<uint64_t>(goal - given, order.size()));
        std::nth_element(order.begin(), order.begin() + ptrdiff_t(take), order.end(),
                         [](const auto& a, const auto& b) {
                             return a.first > b.first ||
                                    (a.first == b.first && a.second < b.second);
                         });
        for (size_t j = 0; j < take; ++j)
            ++extra[order[j].second];
        given += take;
    }
    for (size_t i = 0; i < P; ++i)
        result.target[i] = counts[i] + uint32_t(extra[i]);
    result.given = given;
    return result;
}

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
    FloatExrSpec spec(w, w, {"spp"}, Imf::ZIP_COMPRESSION);
    Imf::Header& h = spec.header;
    h.insert("pixent:criterion", Imf::StringAttribute(info.criterion));
    h.insert("pixent:source", Imf::StringAttribute(info.source));
    h.insert("pixent:budget", Imf::FloatAttribute(float(info.budget)));
    h.insert("pixent:max_spp", Imf::IntAttribute(int(info.max_spp)));
    h.insert("pixent:extra", Imf::StringAttribute(std::to_string(info.given)));
    return write_float_exr_uncommitted(
        path, spec, [&](int y0, int y1, std::span<float> out) {
            const size_t first = size_t(y0 - w.min.y) * size_t(spec.width());
            std::copy_n(target.begin() + ptrdiff_t(first),
                        size_t(y1 - y0) * size_t(spec.width()), out.begin());
            return Status();
        });
}

Expected<SppMap> read_spp_map(const std::string& path, uint64_t max_memory) {
    if (Status s = check_exr_headers(path, max_memory); !s)
        return Error{s.error()};
    auto fail = [&](std::string what) -> Error {
        std::replace(what.begin(), what.end(), '\n', ' ');
        return Error{path + ": " + what};
    };
    SppMap map;
    std::vector<float> values;
    try {
        Imf::InputFile in(path.c_str(), Imf::globalThreadCount());
        const Imf::Header& header = in.header();
        if (header.hasType() && Imf::isDeepData(header.type()))
            return fail("a deep image, not a sample-count map");
        if (!header.channels().findChannel("spp"))
            return fail("no spp channel");
        const Imath::Box2i& w = header.dataWindow();
        const uint64_t width = uint64_t(int64_t(w.max.x) - w.min.x + 1);
        const uint64_t height = uint64_t(int64_t(w.max.y) - w.min.y + 1);
        // The float read and the counts: 8 bytes a pixel.
        if (max_memory && width * height > max_memory / 8)
            return fail("map of " + std::to_string(width) + "x" + std::to_string(height) +
                        " pixels needs more memory than the limit allows");
        map.data_window = w;
        values.resize(size_t(width * height));
        // Pixel (x, y) at base + x * 4 + y * 4 * width: the base is offset by the origin.
        const ptrdiff_t origin =
            ptrdiff_t(w.min.x) + ptrdiff_t(w.min.y) * ptrdiff_t(width);
        Imf::FrameBuffer fb;
        fb.insert("spp",
                  Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data() - origin),
                             sizeof(float), sizeof(float) * size_t(width)));
        in.setFrameBuffer(fb);
        in.readPixels(w.min.y, w.max.y);
    } catch (const std::exception& e) {
        return fail(e.what());
    }
    map.spp.resize(values.size());
    for (size_t i = 0; i < values.size(); ++i) {
        const float v = values[i];
        if (!std::isfinite(v) || v < 0 || v > 4294967295.f || v != std::floor(v))
            return fail("spp value " + std::to_string(v) + " at pixel " +
                        std::to_string(i) + " is not a ray count");
        map.spp[i] = uint32_t(v);
    }
    return map;
}

} // namespace pixent
