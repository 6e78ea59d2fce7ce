// load_gltf: tinygltf parses the file and decodes images (stb_image, OpenImageIO where
// stb fails); the document is checked by validate_model, then the node hierarchy of
// the scene is flattened into world-space meshes, lights and cameras. The pieces are
// in images.cpp, primitives.cpp, nodes.cpp, materials.cpp and glb.cpp (build.h).
#include "tracer/gltf/build.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace pixent {

namespace {

using gltf::MemoryBudget;

// The first extension that `json`, a glTF document's text, lists in extensionsRequired
// and the loader does not support, or "". Used only to explain why tinygltf refused a
// document: a compression extension's buffer without data, for one, which tinygltf
// reports as a bad buffer.
std::string unsupported_required_extension(std::string_view json) {
    const std::string_view key = "\"extensionsRequired\"";
    size_t at = json.find(key);
    if (at == std::string_view::npos)
        return "";
    at += key.size();
    auto skip_space = [&] {
        while (at < json.size() && std::isspace(static_cast<unsigned char>(json[at])))
            ++at;
    };
    auto expect = [&](char c) {
        skip_space();
        return at < json.size() && json[at++] == c;
    };
    if (!expect(':') || !expect('['))
        return "";
    for (;;) {
        if (!expect('"'))
            return "";
        const size_t end = json.find_first_of("\"\\", at);
        if (end == std::string_view::npos || json[end] != '"')
            return "";
        const std::string name(json.substr(at, end - at));
        if (!gltf::extension_supported(name) && !gltf::extension_done_without(name))
            return name;
        at = end + 1;
        skip_space();
        if (at >= json.size() || json[at] != ',')
            return "";
        ++at;
    }
}

// An error where the document's JSON nests deeper than a glTF document may
// (gltf::kMaxJsonDepth)
Status check_nesting(std::string_view json) {
    if (gltf::json_nesting_depth(json) <= gltf::kMaxJsonDepth)
        return {};
    return Error{"document: its JSON nests more than " +
                 std::to_string(gltf::kMaxJsonDepth) + " levels deep"};
}

// What the renderer leaves out of a document, said once for each kind, so that a model
// with 200 materials gets one line and not 200.
void warn_left_out(const tinygltf::Model& m, std::vector<std::string>& warnings) {
    std::string ignored;
    for (const std::string& e : m.extensionsUsed)
        if (!gltf::extension_read(e))
            ignored += (ignored.empty() ? "" : ", ") + e;
    if (!ignored.empty())
        warnings.push_back("extensions ignored: " + ignored);
    if (!m.animations.empty())
        warnings.push_back(std::to_string(m.animations.size()) +
                           (m.animations.size() == 1 ? " animation" : " animations") +
                           " ignored: nodes, skins and morph targets rendered as the "
                           "nodes and the weights give them");
}

// True when `text` may be JSON: after a byte order mark and white space, an object or
// an array begins.
bool looks_like_json(std::string_view text) {
    if (text.substr(0, 3) == "\xEF\xBB\xBF")
        text.remove_prefix(3);
    const size_t first = text.find_first_not_of(" \t\r\n");
    return first != std::string_view::npos && (text[first] == '{' || text[first] == '[');
}

// tinygltf's parse refused the document: why, in one line. A file neither GLB nor JSON
// is not glTF; broken JSON keeps nlohmann-json's where and why, without its exception's
// name.
Error parse_error(const gltf::LoadContext& images, const std::string& err,
                  std::string_view json) {
    if (images.error.empty() && !looks_like_json(json))
        return Error{"not a glTF 2.0 file (.gltf or .glb)"};
    std::string error = !images.error.empty() ? images.error : gltf::first_line(err);
    if (const size_t tag = error.find("[json.exception."); tag != std::string::npos)
        if (const size_t end = error.find("] ", tag); end != std::string::npos)
            error.erase(tag, end + 2 - tag);
    if (error.empty())
        error = "not a glTF file tinygltf can read";
    const std::string extension = unsupported_required_extension(json);
    if (!extension.empty())
        error = "document: required extension '" + extension +
                "' is not supported (tinygltf: " + error + ")";
    return Error{error};
}

// tinygltf's parse threw `e`: why, in one line. tinygltf 2.7 indexes past the data of
// a GLB's buffer whose byteLength is 0 (glTF 2.0 requires at least 1), so that case is
// named; any other exception keeps its message.
Error thrown_error(const std::exception& e, std::string_view json) {
    const nlohmann::json j =
        nlohmann::json::parse(json.begin(), json.end(), nullptr, false);
    if (!j.is_discarded() && j.is_object() && j.contains("buffers") &&
        j["buffers"].is_array())
        for (size_t i = 0; i < j["buffers"].size(); ++i) {
            const nlohmann::json& buffer = j["buffers"][i];
            if (buffer.is_object() && buffer.contains("byteLength") &&
                buffer["byteLength"].is_number() && buffer["byteLength"] < 1)
                return Error{"buffer " + std::to_string(i) +
                             ": byteLength is below 1 (glTF 2.0 requires at least 1)"};
        }
    return Error{std::string("document: tinygltf could not parse it (") +
                 gltf::first_line(e.what()) + ")"};
}

// The load once tinygltf has parsed: checks, external images, materials, meshes.
// `parse(loader, model, err, warn)` runs tinygltf's parse; `json()` gives the document's
// text, to explain a parse that failed.
template <typename Parse, typename Json>
Expected<Scene> load_model(const Parse& parse, const Json& json, const std::string& path,
                           const std::string& dir, const LoadOptions& options) {
    // Parse the document
    MemoryBudget budget(options.max_memory);
    gltf::LoadContext images;
    images.budget = &budget;
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&gltf::load_image_data, &images);
    loader.SetFsCallbacks({&tinygltf::FileExists, &tinygltf::ExpandFilePath,
                           &gltf::read_whole_file, &tinygltf::WriteWholeFile, &images});
    tinygltf::Model model;
    std::string err, warn;
    try {
        if (!parse(loader, model, err, warn))
            return parse_error(images, err, json());
    } catch (const std::bad_alloc&) {
        return Error{"document: not enough memory to parse it"};
    } catch (const std::exception& e) {
        return thrown_error(e, json());
    }
    // Decode the compressed buffers and check the document
    if (Status s = gltf::decode_meshopt(model, budget); !s)
        return Error{s.error()};
    if (Status s = gltf::validate_model(model); !s)
        return Error{s.error()};
    // Read the external images tinygltf could not
    for (size_t i = 0; i < model.images.size(); ++i)
        if (model.images[i].image.empty() && !images.undecodable.count(int(i)))
            if (Status s =
                    gltf::load_external_image(model.images[i], int(i), dir, images);
                !s)
                return Error{s.error()};
    // Build the materials, then the meshes, lights and cameras
    Scene out;
    out.path = path;
    warn_left_out(model, out.warnings);
    if (Status s = gltf::build_materials(model, out, images); !s)
        return Error{s.error()};
    gltf::NodeBuilder builder(model, out, budget);
    if (Status s = builder.decode(); !s)
        return Error{s.error()};
    // Decoded: the file's bytes are no longer needed while the world-space copies are
    // made
    std::vector<tinygltf::Buffer>().swap(model.buffers);
    std::vector<tinygltf::Image>().swap(model.images);
    if (Status s = builder.instantiate(); !s)
        return Error{s.error()};
    return out;
}

// A document in memory; `path` names it in the scene
Expected<Scene> load_bytes(const std::vector<unsigned char>& bytes,
                           const std::string& base_dir, const std::string& path,
                           const LoadOptions& options) {
    const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    if (Status s = check_nesting(gltf::document_json(bytes.data(), bytes.size())); !s)
        return Error{s.error()};
    MemoryBudget file_budget(options.max_memory);
    if (Status s = file_budget.reserve(bytes.size(), 1, "the document"); !s)
        return Error{s.error()};
    if (binary)
        if (Status s = gltf::check_glb_bytes(bytes); !s)
            return Error{s.error()};
    return load_model(
        [&](tinygltf::TinyGLTF& loader, tinygltf::Model& model, std::string& err,
            std::string& warn) {
            const unsigned size = unsigned(std::min<size_t>(bytes.size(), UINT32_MAX));
            if (binary)
                return loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                                   size, base_dir);
            return loader.LoadASCIIFromString(&model, &err, &warn,
                                              reinterpret_cast<const char*>(bytes.data()),
                                              size, base_dir);
        },
        [&] { return gltf::document_json(bytes.data(), bytes.size()); }, path, base_dir,
        options);
}

// The whole file at `path`
Expected<std::vector<unsigned char>> read_file(const std::string& path) {
    std::error_code ec;
    const uintmax_t size = std::filesystem::file_size(path, ec);
    std::vector<unsigned char> bytes(ec ? 0 : size_t(size));
    std::ifstream file(path, std::ios::binary);
    if (ec ||
        !file.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size())))
        return Error{"cannot read the file"};
    return bytes;
}

} // namespace

Expected<Scene> load_gltf(const std::string& path, const LoadOptions& options) {
    const bool binary = gltf::is_binary_gltf(path);
    const std::string folder = std::filesystem::path(path).parent_path().string();
    if (binary)
        if (Status s = gltf::check_glb_file(path); !s)
            return Error{s.error()};
    const std::string json = gltf::document_json(path);
    if (Status s = check_nesting(json); !s)
        return Error{s.error()};
    // A document with what tinygltf 2.7 would refuse goes to it from memory, rewritten
    // (gltf::rewritten_for_tinygltf)
    if (gltf::needs_rewrite(json)) {
        // A .gltf's JSON is the whole file, already read; a GLB's chunks are read now
        std::vector<unsigned char> bytes;
        if (binary) {
            Expected<std::vector<unsigned char>> file = read_file(path);
            if (!file)
                return Error{file.error()};
            bytes = std::move(*file);
        } else {
            bytes.assign(json.begin(), json.end());
        }
        std::vector<unsigned char> rewritten = gltf::rewritten_for_tinygltf(bytes);
        if (!rewritten.empty()) {
            std::vector<unsigned char>().swap(bytes);
            return load_bytes(rewritten, folder, path, options);
        }
    }
    return load_model(
        [&](tinygltf::TinyGLTF& loader, tinygltf::Model& model, std::string& err,
            std::string& warn) {
            return binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                          : loader.LoadASCIIFromFile(&model, &err, &warn, path);
        },
        [&] { return gltf::document_json(path); }, path, folder, options);
}

Expected<Scene> load_gltf_from_memory(const std::vector<unsigned char>& bytes,
                                      const std::string& base_dir,
                                      const LoadOptions& options) {
    const std::vector<unsigned char> rewritten = gltf::rewritten_for_tinygltf(bytes);
    return load_bytes(rewritten.empty() ? bytes : rewritten, base_dir,
                      base_dir + "/(memory)", options);
}

} // namespace pixent
