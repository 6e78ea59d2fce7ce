// The fixture of the compressed-geometry tests (Draco, meshopt): BoxTextured as the
// loader reads it, a folder of the test's own to write encoded documents into, and a
// GLB writer.
#pragma once

#include "tracer/scene.h"

#include "tests/support/scratch.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace pixent::test {

inline std::filesystem::path repo(const std::string& relative) {
    return std::filesystem::path(PIXENT_SOURCE_DATA_DIR).parent_path() / relative;
}

// `path` as a GLB: the JSON chunk, then a BIN chunk of `bin` (glTF 2.0 section 4.4),
// both padded to four bytes
inline std::string write_glb(const std::filesystem::path& path, std::string json,
                             std::string bin) {
    json.append((4 - json.size() % 4) % 4, ' ');
    bin.append((4 - bin.size() % 4) % 4, '\0');
    std::string glb;
    auto u32 = [&](uint32_t v) {
        for (int b = 0; b < 4; ++b)
            glb.push_back(char(v >> (8 * b)));
    };
    glb += "glTF";
    u32(2);
    u32(uint32_t(12 + 8 + json.size() + 8 + bin.size()));
    u32(uint32_t(json.size()));
    glb += "JSON" + json;
    u32(uint32_t(bin.size()));
    glb += std::string("BIN\0", 4) + bin;
    std::filesystem::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary).write(glb.data(), std::streamsize(glb.size()));
    return path.string();
}

class CompressedBoxTest : public ::testing::Test {
protected:
    void SetUp() override {
        m_dir = pixent::test::scratch_dir();
        pixent::Expected<pixent::Scene> loaded = pixent::load_gltf(
            repo("data/gltf/BoxTextured/glTF/BoxTextured.gltf").string());
        ASSERT_TRUE(loaded) << loaded.error();
        m_model = std::move(*loaded);
        ASSERT_EQ(m_model.meshes.size(), 1u);
    }

    // The document fails to load with one line that holds `message_part`
    void expect_failure(const std::string& path, const std::string& message_part) {
        pixent::Expected<pixent::Scene> loaded = pixent::load_gltf(path);
        EXPECT_FALSE(loaded);
        const std::string error = loaded ? std::string() : loaded.error();
        EXPECT_NE(error.find(message_part), std::string::npos) << error;
        EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    }

    std::filesystem::path m_dir;
    pixent::Scene m_model;
};

} // namespace pixent::test
