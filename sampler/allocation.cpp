#include "sampler/allocation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

namespace pixent {

Status AllocationOptions::validate() const {
    if (!(budget >= 0) || !std::isfinite(budget))
        return Error{"budget must be a non-negative number of rays, not " +
                     std::to_string(budget)};
    if (max_spp < 1)
        return Error{"max-spp must be at least 1"};
    return {};
}

namespace {

// What the map and the counts give each pixel: its weight (negative and NaN values
// count as 0) and its room below the cap.
struct Pixels {
    std::span<const float> map;
    std::span<const uint32_t> counts;
    uint32_t max_spp;

    size_t size() const { return counts.size(); }
    double weight(size_t i) const {
        const double m = i < map.size() ? double(map[i]) : 0.0;
        return std::isfinite(m) && m > 0 ? m : 0.0;
    }
    double room(size_t i) const {
        return counts[i] >= max_spp ? 0.0 : double(max_spp - counts[i]);
    }
};

// Exact (real) shares of `requested` rays, found by repeated capping: a pixel whose
// share would pass its cap is fixed at the cap, and the rest is shared again among the
// others (uniformly where their weights are all 0).
std::vector<double> exact_shares(const Pixels& px, uint64_t requested) {
    const size_t P = px.size();
    std::vector<double> share(P, 0.0);
    std::vector<char> capped(P, 0);
    for (size_t i = 0; i < P; ++i)
        capped[i] = px.room(i) <= 0;
    double remaining = double(requested);
    for (;;) {
        double total = 0;
        size_t open = 0;
        for (size_t i = 0; i < P; ++i) {
            if (capped[i])
                continue;
            total += px.weight(i);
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
                remaining * (uniform ? 1.0 / double(open) : px.weight(i) / total);
            if (s >= px.room(i)) {
                capped[i] = 1;
                share[i] = px.room(i);
                remaining -= px.room(i);
                changed = true;
            }
        }
        if (!changed) {
            for (size_t i = 0; i < P; ++i)
                if (!capped[i])
                    share[i] =
                        remaining * (uniform ? 1.0 / double(open) : px.weight(i) / total);
            break;
        }
        if (remaining <= 0)
            break;
    }
    return share;
}

// Whole extra rays by largest remainders: floors first, then one more ray to the pixels
// with room and the largest fractional parts (ties to the lower index) until the sum is
// `requested` or every pixel is capped, so each count is within one ray of its share.
std::vector<uint64_t> round_shares(const Pixels& px, const std::vector<double>& share,
                                   uint64_t requested, uint64_t& given) {
    const size_t P = px.size();
    std::vector<uint64_t> extra(P);
    given = 0;
    for (size_t i = 0; i < P; ++i) {
        extra[i] = uint64_t(std::floor(share[i]));
        given += extra[i];
    }
    uint64_t goal = requested;
    double capacity = 0;
    for (size_t i = 0; i < P; ++i)
        capacity += px.room(i);
    if (double(goal) > capacity)
        goal = uint64_t(capacity);
    if (given >= goal)
        return extra;
    // A selection, not a sort
    std::vector<std::pair<double, size_t>> order;
    order.reserve(P);
    for (size_t i = 0; i < P; ++i)
        if (double(extra[i]) + 1 <= px.room(i))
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
    return extra;
}

} // namespace

// Share the extra rays out by the map, capping pixels at max_spp and giving what a
// cap refuses to the others in proportion (docs/file-formats.md section 5).
Allocation allocate(std::span<const float> map, std::span<const uint32_t> counts,
                    const AllocationOptions& options) {
    const size_t P = counts.size();
    Allocation result;
    result.target.assign(counts.begin(), counts.end());
    result.requested = options.extra ? *options.extra
                                     : uint64_t(std::llround(options.budget * double(P)));
    if (P == 0 || result.requested == 0)
        return result;
    const Pixels px{map, counts, options.max_spp};
    const std::vector<double> share = exact_shares(px, result.requested);
    const std::vector<uint64_t> extra =
        round_shares(px, share, result.requested, result.given);
    for (size_t i = 0; i < P; ++i)
        result.target[i] = counts[i] + uint32_t(extra[i]);
    return result;
}

ErrorAllocation allocate_to_error(std::span<const float> relerr,
                                  std::span<const uint32_t> counts, double target,
                                  uint32_t max_spp) {
    ErrorAllocation result;
    result.shares.target.assign(counts.begin(), counts.end());
    for (size_t p = 0; p < counts.size(); ++p) {
        const double e = relerr[p];
        const uint32_t n = counts[p];
        if (!(e >= target)) {
            ++result.converged;
            continue;
        }
        if (n >= max_spp)
            continue;
        const double ratio = e / target;
        const double needed = std::ceil(double(n) * ratio * ratio);
        const double most = std::min(2.0 * std::max<uint32_t>(n, 1), double(max_spp));
        const double least = std::max(double(n) + 1, std::ceil(1.25 * double(n)));
        const uint32_t next = uint32_t(std::clamp(needed, std::min(least, most), most));
        result.shares.target[p] = next;
        result.shares.given += next - n;
    }
    result.shares.requested = result.shares.given;
    return result;
}

namespace {

std::string region_name(const RegionInput& r) {
    return "region " + std::to_string(r.x0) + "," + std::to_string(r.y0) + "," +
           std::to_string(r.x0 + r.width - 1) + "," + std::to_string(r.y0 + r.height - 1);
}

// The frame's map and counts, assembled from regions that cover it once each.
Status assemble(std::span<const RegionInput> regions, int frame_width, int frame_height,
                std::vector<float>& map, std::vector<uint32_t>& counts) {
    const size_t P = size_t(frame_width) * size_t(frame_height);
    map.assign(P, 0.0f);
    counts.assign(P, 0);
    std::vector<char> covered(P, 0);
    for (const RegionInput& r : regions) {
        const size_t n = size_t(r.width) * size_t(r.height);
        if (r.width <= 0 || r.height <= 0 || r.x0 < 0 || r.y0 < 0 ||
            r.x0 + r.width > frame_width || r.y0 + r.height > frame_height)
            return Error{region_name(r) + ": not inside the " +
                         std::to_string(frame_width) + "x" +
                         std::to_string(frame_height) + " frame"};
        if (r.map.size() != n || r.counts.size() != n)
            return Error{region_name(r) + ": its map or counts are not of its size"};
        for (int y = 0; y < r.height; ++y)
            for (int x = 0; x < r.width; ++x) {
                const size_t i = size_t(y) * size_t(r.width) + size_t(x);
                const size_t p =
                    size_t(r.y0 + y) * size_t(frame_width) + size_t(r.x0 + x);
                if (covered[p]++)
                    return Error{region_name(r) + ": overlaps another region at (" +
                                 std::to_string(r.x0 + x) + ", " +
                                 std::to_string(r.y0 + y) + ")"};
                map[p] = r.map[i];
                counts[p] = r.counts[i];
            }
    }
    for (size_t p = 0; p < P; ++p)
        if (!covered[p])
            return Error{"no region covers pixel (" + std::to_string(p % frame_width) +
                         ", " + std::to_string(p / frame_width) + ")"};
    return {};
}

} // namespace

// The regions' pixels in the full frame's order, shared out at once: the caps and the
// largest remainders see every pixel of the frame, as one machine's run does.
Expected<RegionAllocation> allocate_regions(std::span<const RegionInput> regions,
                                            int frame_width, int frame_height,
                                            const AllocationOptions& options) {
    std::vector<float> map;
    std::vector<uint32_t> counts;
    if (Status s = assemble(regions, frame_width, frame_height, map, counts); !s)
        return Error{s.error()};
    const Allocation whole = allocate(map, counts, options);
    RegionAllocation result;
    result.requested = whole.requested;
    result.given = whole.given;
    for (const RegionInput& r : regions) {
        std::vector<uint32_t>& t = result.target.emplace_back();
        t.reserve(size_t(r.width) * size_t(r.height));
        for (int y = 0; y < r.height; ++y)
            for (int x = 0; x < r.width; ++x)
                t.push_back(whole.target[size_t(r.y0 + y) * size_t(frame_width) +
                                         size_t(r.x0 + x)]);
    }
    return result;
}

std::vector<uint64_t> refinement_shares(double budget, size_t pixels, int refinements) {
    if (refinements < 1)
        return {};
    const uint64_t total = uint64_t(std::llround(budget * double(pixels)));
    const uint64_t n = uint64_t(refinements);
    std::vector<uint64_t> shares(n);
    for (uint64_t j = 1; j <= n; ++j)
        shares[j - 1] = total * j / n - total * (j - 1) / n;
    return shares;
}

double top_decile_share(std::span<const uint32_t> before,
                        std::span<const uint32_t> after) {
    std::vector<uint64_t> extra(before.size());
    uint64_t given = 0;
    for (size_t p = 0; p < before.size(); ++p) {
        extra[p] = after[p] - before[p];
        given += extra[p];
    }
    std::sort(extra.begin(), extra.end(), std::greater<>());
    uint64_t top = 0;
    for (size_t p = 0; p < std::max<size_t>(extra.size() / 10, 1); ++p)
        top += extra[p];
    return given ? double(top) / double(given) : 0.0;
}

} // namespace pixent
