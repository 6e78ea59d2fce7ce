// Where the plugin tests find the plugin, the tools and their scratch space, and how
// they run a tool.
#pragma once

#include <string>
#include <vector>

namespace pixent::test {

// The build tree's plugin folder, for OIIO_LIBRARY_PATH and plugin_searchpath.
std::string plugin_dir();
// The plugin module itself.
std::string plugin_file();
// A fresh, empty folder for one test, under the build tree.
std::string scratch_dir(const std::string& test_name);

struct CommandResult {
    int status = -1; // exit status, or -1 if the command did not exit normally
    std::string out, err;
};
// Runs a shell command line with stdout and stderr captured apart.
CommandResult run(const std::string& command);

// Single-quotes a word for the shell.
std::string quote(const std::string& word);

// The lines of `text` that start with `prefix`.
std::vector<std::string> lines_starting_with(const std::string& text,
                                             const std::string& prefix);

// The contract's channel list of the maps (docs/file-formats.md section 4), spelled out
// here so that a change in the library cannot move the test with it.
const std::vector<std::string>& contract_channels();

// Binary entropy in bits, h(x) = -x log2 x - (1 - x) log2 (1 - x), for expected values.
double h2(double x);

} // namespace pixent::test
