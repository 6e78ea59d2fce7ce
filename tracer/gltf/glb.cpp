// The GLB container: its header and chunk lengths checked before tinygltf reads them,
// and the JSON text of a document, .gltf or GLB.
#include "tracer/gltf/build.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace pixent::gltf {

namespace {

uint32_t little_endian_32(const unsigned char* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
           uint32_t(p[3]) << 24;
}

// tinygltf 2.7 trusts the lengths in a GLB's header and chunk headers: a chunk that
// claims more bytes than the file holds makes it copy past the end of its buffer (found
// by fuzz-gltf). The container is walked here first, through `read(offset, n, out)`,
// which reads n bytes at offset of a file of `size` bytes.
template <typename Read>
Status check_glb_container(uint64_t size, const Read& read) {
    unsigned char header[12];
    if (size < 12 || !read(0, 12, header))
        return Error{"GLB file of " + std::to_string(size) +
                     " bytes: shorter than its header"};
    const uint64_t length = little_endian_32(header + 8);
    if (length > size)
        return Error{"GLB header claims " + std::to_string(length) +
                     " bytes, the file holds " + std::to_string(size)};
    for (uint64_t at = 12; at < length;) {
        unsigned char chunk[8];
        if (at + 8 > length || !read(at, 8, chunk))
            return Error{"GLB chunk header at byte " + std::to_string(at) +
                         " runs past the end"};
        const uint64_t chunk_length = little_endian_32(chunk);
        if (at + 8 + chunk_length > length)
            return Error{"GLB chunk at byte " + std::to_string(at) + " claims " +
                         std::to_string(chunk_length) +
                         " bytes, past the end of the file (" + std::to_string(length) +
                         " bytes)"};
        at += 8 + chunk_length;
    }
    return {};
}

} // namespace

Status check_glb_bytes(const std::vector<unsigned char>& bytes) {
    return check_glb_container(bytes.size(), [&](uint64_t at, size_t n,
                                                 unsigned char* out) {
        std::memcpy(out, bytes.data() + at, n); // at + n <= size, checked by the caller
        return true;
    });
}

Status check_glb_file(const std::string& path) {
    std::error_code ec;
    const uintmax_t size = std::filesystem::file_size(path, ec);
    std::ifstream file(path, std::ios::binary);
    if (ec || !file)
        return Error{"cannot read the file"};
    return check_glb_container(
        uint64_t(size), [&](uint64_t at, size_t n, unsigned char* out) {
            file.seekg(std::streamoff(at));
            return bool(file.read(reinterpret_cast<char*>(out), std::streamsize(n)));
        });
}

bool is_binary_gltf(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    char magic[4] = {};
    return file.read(magic, 4) && std::memcmp(magic, "glTF", 4) == 0;
}

std::string_view document_json(const unsigned char* bytes, size_t size) {
    if (size >= 4 && std::memcmp(bytes, "glTF", 4) == 0) {
        if (size < 20)
            return "";
        return std::string_view(
            reinterpret_cast<const char*>(bytes) + 20,
            std::min<size_t>(little_endian_32(bytes + 12), size - 20));
    }
    return std::string_view(reinterpret_cast<const char*>(bytes), size);
}

std::string document_json(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    std::vector<unsigned char> bytes(20);
    file.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
    bytes.resize(size_t(file.gcount()));
    const bool glb = bytes.size() == 20 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    std::error_code ec;
    const size_t rest = glb ? little_endian_32(bytes.data() + 12)
                            : size_t(std::filesystem::file_size(path, ec));
    if (ec)
        return "";
    bytes.resize(bytes.size() + rest);
    file.read(reinterpret_cast<char*>(bytes.data()) + (bytes.size() - rest),
              std::streamsize(rest));
    return std::string(document_json(bytes.data(), bytes.size()));
}
} // namespace pixent::gltf
