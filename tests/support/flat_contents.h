// A flat image file's contents as runs of the same rays must agree on them: every
// channel's pixels and the header, but for the time it was written and the time its
// render took (docs/file-formats.md, "Flat image").
#pragma once

#include <filesystem>
#include <string>

namespace pixent::test {

// The pixels' bytes and the header's other attributes, as one string; "" when the file
// cannot be read.
std::string flat_contents(const std::filesystem::path& path);

} // namespace pixent::test
