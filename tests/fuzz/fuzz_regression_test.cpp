// Every file that once crashed a fuzz target (tests/fuzz/regressions/<target>/), and
// every seed of its corpus, through the same entry point as the libFuzzer target. A
// crash or a sanitizer report fails the test; a refused input is the expected outcome.
#include "tests/fuzz/fuzz_entry.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

using Entry = void (*)(const uint8_t*, size_t);

const fs::path kFuzz = PIXENT_FUZZ_DIR;
const fs::path kData = PIXENT_TEST_DATA_DIR;

// The regular files under `dirs`, recursively, without licences and notes.
std::vector<fs::path> inputs(const std::vector<fs::path>& dirs) {
    std::vector<fs::path> files;
    for (const fs::path& dir : dirs) {
        if (!fs::is_directory(dir))
            continue;
        for (const auto& e : fs::recursive_directory_iterator(dir)) {
            const std::string name = e.path().filename().string();
            if (e.is_regular_file() && name.rfind("LICENSE", 0) != 0 &&
                e.path().extension() != ".md" && e.path().extension() != ".json")
                files.push_back(e.path());
        }
    }
    std::sort(files.begin(), files.end());
    return files;
}

void feed(Entry entry, const std::vector<fs::path>& files) {
    for (const fs::path& file : files) {
        SCOPED_TRACE(file.string());
        std::ifstream in(file, std::ios::binary);
        ASSERT_TRUE(in) << "cannot read " << file;
        const std::vector<char> bytes{std::istreambuf_iterator<char>(in),
                                      std::istreambuf_iterator<char>()};
        entry(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    }
}

TEST(FuzzRegression, DeepReaderSurvivesEveryRegressionAndSeed) {
    const auto files = inputs(
        {kFuzz / "regressions/deep_reader", kFuzz / "seeds/deep", kData / "bad-exr"});
    ASSERT_GE(files.size(), 10u);
    feed(&pixent::fuzz::deep_reader, files);
}

TEST(FuzzRegression, SppMapReaderSurvivesEveryRegressionAndSeed) {
    const auto files = inputs({kFuzz / "regressions/spp_map", kFuzz / "seeds/spp_map",
                               kFuzz / "seeds/deep", kData / "bad-exr"});
    ASSERT_GE(files.size(), 10u);
    feed(&pixent::fuzz::spp_map, files);
}

TEST(FuzzRegression, GltfLoaderSurvivesEveryRegressionAndSeed) {
    const auto files =
        inputs({kFuzz / "regressions/gltf", kFuzz / "seeds/gltf", kData / "bad-gltf"});
    ASSERT_GE(files.size(), 10u);
    feed(&pixent::fuzz::gltf, files);
}

TEST(FuzzRegression, PluginSurvivesEveryRegressionAndSeed) {
    const auto files =
        inputs({kFuzz / "regressions/plugin", kFuzz / "seeds/deep", kData / "bad-exr"});
    ASSERT_GE(files.size(), 10u);
    feed(&pixent::fuzz::plugin, files);
}

} // namespace
