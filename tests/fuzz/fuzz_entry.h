// Fuzzing entry points: each takes one input's bytes and runs it through a reader the
// way the programs do. They return normally on every input, well-formed or not; a
// crash, a sanitizer report or a hang is the finding. The libFuzzer targets and the
// regression test share them.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pixent::fuzz {

// The memory limit every entry point gives the readers: small enough that a refused
// claim is found long before libFuzzer's RSS limit.
inline constexpr uint64_t kMaxMemory = uint64_t(4) << 20;

// DeepReader::open on the bytes through an in-memory Imf::IStream, then compute_maps.
void deep_reader(const uint8_t* data, size_t size);
// pixent::read_spp_map on the bytes, written to a temporary .exr file.
void spp_map(const uint8_t* data, size_t size);
// load_gltf_from_memory (JSON or binary by the first bytes), then the Embree scene
// and the camera the renderer would use.
void gltf(const uint8_t* data, size_t size);
// The OIIO plugin: the bytes as X.exr, read back as X.exr.pixent through
// OIIO::ImageInput::open with the build tree's plugin folder as plugin_searchpath.
void plugin(const uint8_t* data, size_t size);

} // namespace pixent::fuzz
