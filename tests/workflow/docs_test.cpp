// The docs tell the truth: the commands the README, docs/usage.md and docs/plugin.md
// show, and the example of pixent-trace --help, run as a user runs them, and the outputs
// they show are what the programs print. A block is tested when the line before it is
// `<!-- tested: commands -->` (the block runs, in order with the file's other such
// blocks, and must succeed) or `<!-- tested: output of COMMAND -->` (COMMAND runs, and
// every line of the block but `...` is a line of its output, in that order, with times
// in seconds and the source folder masked).

#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using pixent::test::lines;
using pixent::test::quote;
using pixent::test::run_shell;

namespace {

const std::string kRepo = PIXENT_SOURCE_DIR;

struct Block {
    std::string output_of; // "" for a block of commands
    std::string text;
};

// The tested blocks of a Markdown file, in order.
std::vector<Block> tested_blocks(const fs::path& markdown) {
    const std::vector<std::string> all = lines(pixent::test::read_text(markdown));
    const std::string commands = "<!-- tested: commands -->";
    const std::string output = "<!-- tested: output of ";
    std::vector<Block> blocks;
    for (size_t i = 0; i + 1 < all.size(); ++i) {
        Block block;
        if (all[i] == commands)
            block.output_of.clear();
        else if (all[i].rfind(output, 0) == 0 && all[i].size() > output.size() + 4)
            block.output_of =
                all[i].substr(output.size(), all[i].size() - output.size() - 4);
        else
            continue;
        EXPECT_EQ(all[i + 1].rfind("```", 0), 0u) << markdown << ": " << all[i];
        for (size_t j = i + 2; j < all.size() && all[j].rfind("```", 0) != 0; ++j)
            block.text += all[j] + "\n";
        blocks.push_back(block);
    }
    return blocks;
}

// Times in seconds ("0.19 s") as "T s", the source folder as /path/to.
std::string masked(std::string text) {
    text = std::regex_replace(text, std::regex("[0-9]+\\.[0-9]+ s\\b"), "T s");
    for (size_t at; (at = text.find(kRepo)) != std::string::npos;)
        text.replace(at, kRepo.size(), "/path/to");
    return text;
}

// A shell in `dir` with the build's programs first on the PATH and the plugin found.
pixent::test::RunResult shell(const fs::path& dir, const std::string& script) {
    pixent::test::RunOptions options;
    options.dir = dir;
    options.env = {std::string("PATH=") + PIXENT_BIN_DIR + ":" + std::getenv("PATH"),
                   std::string("OIIO_LIBRARY_PATH=") + PIXENT_PLUGIN_DIR};
    return run_shell("set -e\n" + script, options);
}

// Runs the blocks of `markdown` in `dir`: every block of commands, then checks every
// output block. Returns how many blocks it tested.
size_t run_blocks(const fs::path& dir, const fs::path& markdown) {
    size_t tested = 0;
    for (const Block& block : tested_blocks(markdown)) {
        SCOPED_TRACE(markdown.string() + ": " +
                     (block.output_of.empty() ? block.text : block.output_of));
        const auto r = shell(dir, block.output_of.empty() ? block.text : block.output_of);
        EXPECT_EQ(r.status, 0) << r.out << r.err;
        ++tested;
        if (block.output_of.empty())
            continue;
        const std::vector<std::string> got = lines(masked(r.out));
        size_t at = 0;
        for (const std::string& line : lines(masked(block.text))) {
            if (line == "...")
                continue;
            while (at < got.size() && got[at] != line)
                ++at;
            EXPECT_LT(at, got.size()) << "not printed: " << line << "\nprinted:\n"
                                      << masked(r.out);
            if (at == got.size())
                break;
            ++at;
        }
    }
    return tested;
}

} // namespace

// The README's blocks, docs/usage.md's three steps, heat map and outputs, then
// docs/plugin.md's, on usage.md's files.
TEST(Docs, TheReadmeAndPluginPagesShowWhatTheProgramsDo) {
    const fs::path dir = pixent::test::scratch_dir();
    fs::create_directory_symlink(fs::path(kRepo) / "data", dir / "data");
    run_blocks(dir, fs::path(kRepo) / "README.md");
    EXPECT_GE(run_blocks(dir, fs::path(kRepo) / "docs/usage.md"), 4u);
    EXPECT_GE(run_blocks(dir, fs::path(kRepo) / "docs/plugin.md"), 1u);
}

// pixent-trace --help's example, every command as it is printed, scene.gltf being the
// Cornell box: the flattened deep file's RGB is pass1.exr's as idiff says.
TEST(Docs, PixentTraceHelpExampleRuns) {
    const fs::path dir = pixent::test::scratch_dir();
    const fs::path box = fs::path(kRepo) / "data/cornell-box";
    fs::copy_file(box / "cornell-box.gltf", dir / "scene.gltf");
    fs::copy_file(box / "cornell-box.bin", dir / "cornell-box.bin");
    const auto help = shell(dir, "pixent-trace --help");
    ASSERT_EQ(help.status, 0);
    std::string script;
    const std::regex command("^    (pixent-|oiiotool |idiff ).*");
    bool continued = false; // the line before ended in a backslash
    for (const std::string& line : lines(help.out)) {
        if (continued || std::regex_match(line, command)) {
            script += (continued ? line : line.substr(4)) + "\n";
            continued = !line.empty() && line.back() == '\\';
        }
    }
    EXPECT_NE(script.find("--flatten"), std::string::npos) << help.out;
    EXPECT_NE(script.find("idiff"), std::string::npos) << help.out;
    const auto r = shell(dir, script);
    EXPECT_EQ(r.status, 0) << script << r.out << r.err;
    EXPECT_NE(r.out.find("PASS"), std::string::npos) << r.out;
}
