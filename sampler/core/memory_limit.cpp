#include "sampler/core/memory_limit.h"

#include <malloc.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <string>
#include <unistd.h>

namespace pixent {

uint64_t default_max_memory() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) / 2 : 0;
}

std::optional<uint64_t> parse_memory_size(std::string_view view) {
    std::string text(view);
    uint64_t scale = 1;
    if (!text.empty()) {
        const char s = char(std::toupper((unsigned char)text.back()));
        if (s == 'K' || s == 'M' || s == 'G') {
            scale = s == 'K' ? 1ull << 10 : s == 'M' ? 1ull << 20 : 1ull << 30;
            text.pop_back();
        }
    }
    double number = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, number);
    if (text.empty() || ec != std::errc() || ptr != end)
        return std::nullopt;
    const double v = number * double(scale);
    if (!(v >= 0) || !std::isfinite(v) || v >= 18446744073709551615.0)
        return std::nullopt;
    return uint64_t(v);
}

void release_free_memory() {
    malloc_trim(0);
}

} // namespace pixent
