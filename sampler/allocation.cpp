#include "sampler/allocation.h"

#include "sampler/deep_reader.h"
#include "sampler/exr_output.h"
#include "sampler/output_file.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>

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
            const double s = remaining * (uniform ? 1.0 / double(open) : weight(i) / total);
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
                    share[i] = remaining * (uniform ? 1.0 / double(open) : weight(i) / total);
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
                             return a.first > b.first || (a.first == b.first && a.second < b.second);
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
    OIIO::ImageSpec spec(w.max.x - w.min.x + 1, w.max.y - w.min.y + 1, 1,
                         OIIO::TypeDesc::FLOAT);
    spec.x = w.min.x;
    spec.y = w.min.y;
    spec.full_x = spec.x;
    spec.full_y = spec.y;
    spec.full_width = spec.width;
    spec.full_height = spec.height;
    spec.channelnames = {"spp"};
    spec.attribute("compression", "zip");
    spec.attribute("pixent:criterion", info.criterion);
    spec.attribute("pixent:source", info.source);
    spec.attribute("pixent:budget", float(info.budget));
    spec.attribute("pixent:max_spp", int(info.max_spp));
    spec.attribute("pixent:extra", std::to_string(info.given));
    return write_float_exr(path, spec, [&](int y0, int y1, std::span<float> out) {
        const size_t first = size_t(y0 - spec.y) * spec.width;
        std::copy_n(target.begin() + ptrdiff_t(first), size_t(y1 - y0) * spec.width,
                    out.begin());
        return Status();
    });
}

Expected<SppMap> read_spp_map(const std::string& path, uint64_t max_memory) {
    if (Status s = check_exr_headers(path, max_memory); !s)
        return Error{s.error()};
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        std::string message = OIIO::geterror();
        std::replace(message.begin(), message.end(), '\n', ' ');
        return Error{path + ": " + message};
    }
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.deep)
        return Error{path + ": a deep image, not a sample-count map"};
    const int c = spec.channelindex("spp");
    if (c < 0)
        return Error{path + ": no spp channel"};
    if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1)
        return Error{path + ": empty or 3-D data window"};
    // The float read and the counts: 8 bytes a pixel.
    const uint64_t pixels = uint64_t(spec.width) * uint64_t(spec.height);
    if (max_memory && pixels > max_memory / 8)
        return Error{path + ": map of " + std::to_string(spec.width) + "x" +
                     std::to_string(spec.height) +
                     " pixels needs more memory than the limit allows"};
    SppMap map;
    map.data_window = Imath::Box2i({spec.x, spec.y},
                                   {spec.x + spec.width - 1, spec.y + spec.height - 1});
    std::vector<float> values(static_cast<size_t>(pixels));
    if (!in->read_image(0, 0, c, c + 1, OIIO::TypeDesc::FLOAT, values.data()))
        return Error{path + ": " + in->geterror()};
    map.spp.resize(values.size());
    for (size_t i = 0; i < values.size(); ++i) {
        const float v = values[i];
        if (!std::isfinite(v) || v < 0 || v > 4294967295.f || v != std::floor(v))
            return Error{path + ": spp value " + std::to_string(v) + " at pixel " +
                         std::to_string(i) + " is not a ray count"};
        map.spp[i] = uint32_t(v);
    }
    return map;
}

}  // namespace pixent
