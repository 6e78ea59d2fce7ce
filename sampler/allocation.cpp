#include "sampler/allocation.h"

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
