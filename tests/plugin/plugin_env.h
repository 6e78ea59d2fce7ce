// Where the plugin tests find the plugin, and what their checks share.
#pragma once

#include "tests/support/deep_fixture.h"
#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <string>
#include <vector>

namespace pixent::test {

// The build tree's plugin folder, for OIIO_LIBRARY_PATH and plugin_searchpath.
std::string plugin_dir();
// The plugin module itself.
std::string plugin_file();
// The lines of `text` that start with `prefix`.
std::vector<std::string> lines_starting_with(const std::string& text,
                                             const std::string& prefix);

// The contract's channel list of the maps (docs/file-formats.md section 4), spelled out
// here so that a change in the library cannot move the test with it.
const std::vector<std::string>& contract_channels();

// Binary entropy in bits, h(x) = -x log2 x - (1 - x) log2 (1 - x), for expected values.
double h2(double x);

} // namespace pixent::test
