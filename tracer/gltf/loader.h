// Internal pieces of the glTF loader (load_gltf in tracer/scene.h is the public entry):
// the checks of what tinygltf lets through, accessor decoding and the memory budget.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/scene.h"

#include <tiny_gltf.h>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pixent::gltf {

// Running total of the bytes a load implies; refuses what would exceed
// LoadOptions::max_memory
class MemoryBudget {
public:
    explicit MemoryBudget(uint64_t limit) : m_limit(limit) {}
    // Reserves count * size bytes for `what`; the product is checked for 64-bit overflow
    Status reserve(uint64_t count, uint64_t size, const std::string& what);
    uint64_t used() const { return m_used; }

private:
    uint64_t m_limit = 0; // 0 = no limit
    uint64_t m_used = 0;
};

// "mesh 2 ('Box')", "node 0", ... for messages
std::string label(const char* kind, int index, const std::string& name);

// Checks every element of the document, used by the scene or not: references, node
// hierarchy (one parent per node, no loops, scene roots are roots), finite values,
// bufferViews and accessors inside their buffers, camera and light parameters.
Status validate_model(const tinygltf::Model& model);

// The glTF extensions the loader honours; a document that requires any other is refused.
bool extension_supported(const std::string& name);
// A required extension the loader does without, as a renderer missing a decoder does:
// KHR_texture_basisu, whose KTX2 images no library here decodes. A texture with such an
// image alone is left out, with a warning, and the material's factors are used.
bool extension_done_without(const std::string& name);
// Those and the ones it only approximates (KHR_materials_pbrSpecularGlossiness, with a
// warning of its own): the extensions not said to be ignored.
bool extension_read(const std::string& name);

// The image a texture shows: its EXT_texture_webp source where it has one (WebP is
// decoded through OpenImageIO), else its source; -1 for none.
int texture_image(const tinygltf::Texture& texture);

// The bytes of bufferView `view`, checked to lie inside its buffer; an error naming
// `what` if they do not.
Expected<std::span<const unsigned char>>
buffer_view_bytes(const tinygltf::Model& model, int view, const std::string& what);

// A primitive's KHR_draco_mesh_compression data, decoded: every attribute the extension
// names, as floats (normalised integers divided out), and the triangles.
struct DracoPrimitive {
    size_t points = 0;
    std::vector<std::pair<std::string, std::vector<float>>> attributes;
    std::vector<uint32_t> triangles; // 3 per triangle, indices below `points`
    std::vector<float>* find(const std::string& name) {
        for (auto& [n, values] : attributes)
            if (n == name)
                return &values;
        return nullptr;
    }
};

// Three things tinygltf 2.7 refuses that the loader reads: a primitive whose indices
// accessor has no bufferView, which is how a KHR_draco_mesh_compression document
// declares the indices its Draco data holds; an image whose data URI is image/webp; and
// an EXT_meshopt_compression fallback buffer, which has no uri. The document (.gltf
// text or GLB) rewritten: those primitives without their "indices" (the loader takes
// their triangles from the Draco data), those URIs as application/octet-stream (the
// WebP is known by its bytes), those buffers with a placeholder of four bytes
// (decode_meshopt fills them); empty where it has none of them.
std::vector<unsigned char>
rewritten_for_tinygltf(const std::vector<unsigned char>& document);
// Whether a document's JSON text may need that
bool needs_rewrite(std::string_view json);

// How deep the arrays and objects of JSON text nest (strings skipped), and the most a
// document may: tinygltf 2.7 turns extras into values recursively, and some thousands
// of levels overflow the stack. glTF itself nests a dozen levels deep.
int json_nesting_depth(std::string_view json);
constexpr int kMaxJsonDepth = 512;

// EXT_meshopt_compression: decodes every bufferView that carries it into the buffer the
// bufferView names, making room in a fallback buffer (which the rewrite gave a
// placeholder); checks the extension's fields first. Before validate_model.
Status decode_meshopt(tinygltf::Model& model, MemoryBudget& budget);

// Whether the primitive carries KHR_draco_mesh_compression
bool has_draco(const tinygltf::Primitive& primitive);
// Decodes it; `components` gives the floats per element each attribute must have (3 for
// POSITION, ...), from its accessor's type. `who` names the primitive in errors.
Status decode_draco(const tinygltf::Model& model, const tinygltf::Primitive& primitive,
                    const std::string& who, DracoPrimitive& out, MemoryBudget& budget);

// Decodes accessor `index` to floats, `components` per element (accessor type must
// match), applying normalisation of integer components and sparse substitution.
Status read_float_accessor(const tinygltf::Model& model, int index, int components,
                           std::vector<float>& out, MemoryBudget& budget);

// Decodes an index accessor (unsigned byte, short or int scalars)
Status read_index_accessor(const tinygltf::Model& model, int index,
                           std::vector<uint32_t>& out, MemoryBudget& budget);

} // namespace pixent::gltf
