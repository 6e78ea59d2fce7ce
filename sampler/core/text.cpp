#include "sampler/core/text.h"

#include <cstdio>

namespace pixent {

std::string_view trim(std::string_view text) {
    constexpr std::string_view space = " \t\n\r\f\v";
    const size_t first = text.find_first_not_of(space);
    if (first == std::string_view::npos)
        return text.substr(0, 0);
    return text.substr(first, text.find_last_not_of(space) - first + 1);
}

std::vector<std::string_view> split(std::string_view text, char separator) {
    std::vector<std::string_view> fields;
    if (text.empty())
        return fields;
    for (size_t begin = 0;;) {
        const size_t end = text.find(separator, begin);
        fields.push_back(text.substr(begin, end - begin));
        if (end == std::string_view::npos)
            return fields;
        begin = end + 1;
    }
}

std::string join(const std::vector<std::string>& parts, std::string_view separator) {
    std::string joined;
    for (size_t i = 0; i < parts.size(); ++i) {
        if (i)
            joined += separator;
        joined += parts[i];
    }
    return joined;
}

std::string memory_text(uint64_t bytes) {
    constexpr uint64_t KB = 1 << 10, MB = KB << 10, GB = MB << 10;
    if (bytes < KB)
        return std::to_string(bytes) + " B";
    if (bytes < MB)
        return std::to_string(bytes / KB) + " KB";
    char text[64];
    std::snprintf(text, sizeof text, "%.1f %s",
                  double(bytes) / double(bytes < GB ? MB : GB), bytes < GB ? "MB" : "GB");
    return text;
}

} // namespace pixent
