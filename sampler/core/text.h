// pixent: the text helpers several libraries share: trimming, splitting and joining
// option values, and byte counts as messages name them.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace pixent {

// `text` without the spaces, tabs and line ends around it.
std::string_view trim(std::string_view text);

// The fields of `text` between each `separator`, empty ones included: "a,,b" is "a",
// "", "b". An empty text has none.
std::vector<std::string_view> split(std::string_view text, char separator);

// `parts` with `separator` between them.
std::string join(const std::vector<std::string>& parts, std::string_view separator);

// A byte count in binary units with one decimal from MB up: "153 B", "14 KB",
// "14.6 MB", "894.1 GB".
std::string memory_text(uint64_t bytes);

} // namespace pixent
