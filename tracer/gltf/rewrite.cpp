// What tinygltf 2.7 would refuse in a document that the loader reads: the document
// rewritten before tinygltf parses it.
#include "tracer/gltf/loader.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>

namespace pixent::gltf {

namespace {

constexpr const char* kDraco = "KHR_draco_mesh_compression";
constexpr const char* kWebpUri = "data:image/webp;base64,";
constexpr const char* kOctetUri = "data:application/octet-stream;base64,";
constexpr const char* kMeshopt = "EXT_meshopt_compression";
// Four zero bytes: tinygltf wants a buffer to have a uri and at least one byte
constexpr const char* kPlaceholderUri = "data:application/octet-stream;base64,AAAAAA==";

} // namespace

int json_nesting_depth(std::string_view json) {
    int depth = 0, deepest = 0;
    bool in_string = false;
    for (size_t i = 0; i < json.size(); ++i) {
        const char c = json[i];
        if (in_string) {
            if (c == '\\')
                ++i;
            else if (c == '"')
                in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            deepest = std::max(deepest, ++depth);
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return deepest;
}

bool needs_rewrite(std::string_view json) {
    return json.find(kDraco) != std::string_view::npos ||
           json.find(kWebpUri) != std::string_view::npos ||
           json.find(kMeshopt) != std::string_view::npos;
}

std::vector<unsigned char>
rewritten_for_tinygltf(const std::vector<unsigned char>& document) {
    // The JSON text: the whole .gltf, or a GLB's first chunk (its header checked first)
    const bool glb = document.size() >= 4 && std::memcmp(document.data(), "glTF", 4) == 0;
    auto u32 = [&](size_t at) {
        return uint32_t(document[at]) | uint32_t(document[at + 1]) << 8 |
               uint32_t(document[at + 2]) << 16 | uint32_t(document[at + 3]) << 24;
    };
    size_t begin = 0, length = document.size();
    if (glb) {
        if (document.size() < 20 || std::memcmp(document.data() + 16, "JSON", 4) != 0 ||
            u32(12) > document.size() - 20)
            return {};
        begin = 20;
        length = u32(12);
    }
    const char* text = reinterpret_cast<const char*>(document.data()) + begin;
    const std::string_view json_text(text, length);
    // nlohmann-json's dump recurses once a level: a document nested deeper than any glTF
    // is left to the loader, which refuses it
    if (!needs_rewrite(json_text) || json_nesting_depth(json_text) > kMaxJsonDepth)
        return {};
    nlohmann::json j = nlohmann::json::parse(text, text + length, nullptr, false);
    if (j.is_discarded() || !j.is_object())
        return {}; // tinygltf says what is wrong with it
    const nlohmann::json* accessors = j.contains("accessors") ? &j["accessors"] : nullptr;
    bool changed = false;
    // WebP in a data URI: given to tinygltf as octet-stream, which it decodes, and known
    // by its bytes when the image is decoded
    if (j.contains("images") && j["images"].is_array())
        for (nlohmann::json& image : j["images"]) {
            if (!image.is_object() || !image.contains("uri") || !image["uri"].is_string())
                continue;
            const std::string uri = image["uri"].get<std::string>();
            if (uri.rfind(kWebpUri, 0) != 0)
                continue;
            image["uri"] = kOctetUri + uri.substr(std::strlen(kWebpUri));
            changed = true;
        }
    // EXT_meshopt_compression's fallback buffers without a uri (a GLB's first buffer is
    // its binary chunk, and stays as it is)
    if (j.contains("buffers") && j["buffers"].is_array())
        for (size_t b = glb ? 1 : 0; b < j["buffers"].size(); ++b) {
            nlohmann::json& buffer = j["buffers"][b];
            if (!buffer.is_object() || buffer.contains("uri") ||
                !buffer.contains("extensions") || !buffer["extensions"].is_object() ||
                !buffer["extensions"].contains(kMeshopt))
                continue;
            const nlohmann::json& ext = buffer["extensions"][kMeshopt];
            if (!ext.is_object() || !ext.contains("fallback") || ext["fallback"] != true)
                continue;
            buffer["uri"] = kPlaceholderUri;
            buffer["byteLength"] = 4;
            changed = true;
        }
    // Draco primitives' indices, where their accessor has no bufferView
    nlohmann::json no_meshes = nlohmann::json::array();
    nlohmann::json& meshes =
        j.contains("meshes") && j["meshes"].is_array() ? j["meshes"] : no_meshes;
    for (nlohmann::json& mesh : meshes) {
        if (!mesh.is_object() || !mesh.contains("primitives") ||
            !mesh["primitives"].is_array())
            continue;
        for (nlohmann::json& p : mesh["primitives"]) {
            if (!p.is_object() || !p.contains("indices") ||
                !p["indices"].is_number_integer() || !p.contains("extensions") ||
                !p["extensions"].is_object() || !p["extensions"].contains(kDraco))
                continue;
            const int64_t a = p["indices"].get<int64_t>();
            if (accessors && accessors->is_array() && a >= 0 &&
                size_t(a) < accessors->size() && (*accessors)[size_t(a)].is_object() &&
                (*accessors)[size_t(a)].contains("bufferView"))
                continue; // tinygltf takes it as it is
            p.erase("indices");
            changed = true;
        }
    }
    if (!changed)
        return {};
    std::string json = j.dump();
    if (!glb)
        return std::vector<unsigned char>(json.begin(), json.end());
    // The GLB again: header, the new JSON chunk padded with spaces, the chunks after it
    json.append((4 - json.size() % 4) % 4, ' ');
    const size_t rest = document.size() - 20 - length;
    std::vector<unsigned char> out(20 + json.size() + rest);
    auto put = [&](size_t at, uint32_t v) {
        for (int b = 0; b < 4; ++b)
            out[at + size_t(b)] = uint8_t(v >> (8 * b));
    };
    std::memcpy(out.data(), document.data(), 8); // magic and version
    put(8, uint32_t(out.size()));
    put(12, uint32_t(json.size()));
    std::memcpy(out.data() + 16, "JSON", 4);
    std::memcpy(out.data() + 20, json.data(), json.size());
    std::memcpy(out.data() + 20 + json.size(), document.data() + 20 + length, rest);
    return out;
}

} // namespace pixent::gltf
