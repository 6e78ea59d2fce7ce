// EXT_meshopt_compression: bufferViews whose bytes are meshoptimizer's vertex or index
// codec, decoded by Debian's meshoptimizer into the buffer the bufferView names (the
// document's "fallback" buffer, which has no bytes of its own).
#include "tracer/gltf/loader.h"

#include <meshoptimizer.h>

#include <algorithm>

namespace pixent::gltf {

namespace {

constexpr const char* kMeshopt = "EXT_meshopt_compression";

bool is_fallback(const tinygltf::Buffer& buffer) {
    const auto it = buffer.extensions.find(kMeshopt);
    if (it == buffer.extensions.end() || !it->second.IsObject())
        return false;
    const tinygltf::Value& fallback = it->second.Get("fallback");
    return fallback.IsBool() && fallback.Get<bool>();
}

// A non-negative integer member of `ext`, or `fallback` where it is absent; false
// where it is present but not such an integer
bool member(const tinygltf::Value& ext, const char* name, int64_t fallback,
            int64_t& out) {
    if (!ext.Has(name)) {
        out = fallback;
        return fallback >= 0;
    }
    const tinygltf::Value& v = ext.Get(name);
    if (!v.IsNumber())
        return false;
    const double d = v.GetNumberAsDouble();
    if (!(d >= 0 && d <= 9.0e15) || d != double(int64_t(d)))
        return false;
    out = int64_t(d);
    return true;
}

std::string text_member(const tinygltf::Value& ext, const char* name,
                        const char* fallback) {
    if (!ext.Has(name))
        return fallback;
    const tinygltf::Value& v = ext.Get(name);
    return v.IsString() ? v.Get<std::string>() : std::string();
}

// A bufferView to decode, and its extension object.
struct Job {
    size_t view;
    const tinygltf::Value* ext;
};

// The bufferViews that carry the extension, and the bytes each buffer must hold for
// them.
Status find_jobs(const tinygltf::Model& model, std::vector<Job>& jobs,
                 std::vector<uint64_t>& needed) {
    needed.assign(model.buffers.size(), 0);
    for (size_t i = 0; i < model.bufferViews.size(); ++i) {
        const tinygltf::BufferView& view = model.bufferViews[i];
        const auto it = view.extensions.find(kMeshopt);
        if (it == view.extensions.end())
            continue;
        const std::string who = label("bufferView", int(i), view.name) + ": " + kMeshopt;
        if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size())
            return Error{who + ": buffer " + std::to_string(view.buffer) +
                         " does not exist"};
        if (!it->second.IsObject())
            return Error{who + ": not an object"};
        const uint64_t end = uint64_t(view.byteOffset) + uint64_t(view.byteLength);
        needed[size_t(view.buffer)] = std::max(needed[size_t(view.buffer)], end);
        jobs.push_back({i, &it->second});
    }
    return {};
}

// Room for the decoded bytes: a fallback buffer has none of its own (the rewrite gave it
// a placeholder), another must already hold them.
Status make_room(tinygltf::Model& model, const std::vector<uint64_t>& needed,
                 MemoryBudget& budget) {
    for (size_t b = 0; b < model.buffers.size(); ++b) {
        std::vector<unsigned char>& data = model.buffers[b].data;
        if (needed[b] <= data.size())
            continue;
        const std::string who = label("buffer", int(b), model.buffers[b].name);
        if (!is_fallback(model.buffers[b]))
            return Error{who + ": holds " + std::to_string(data.size()) + " bytes, its " +
                         kMeshopt + " bufferViews decode to " +
                         std::to_string(needed[b])};
        if (Status s =
                budget.reserve(needed[b], 1, who + " (decoded from " + kMeshopt + ")");
            !s)
            return s;
        data.assign(size_t(needed[b]), 0);
    }
    return {};
}

// The extension's members, checked against each other and the buffers.
struct Compressed {
    int64_t source = -1, offset = 0, length = 0, stride = 0, count = 0;
    std::string mode, filter;
    bool attributes() const { return mode == "ATTRIBUTES"; }
    bool triangles() const { return mode == "TRIANGLES"; }
    bool indices() const { return mode == "INDICES"; }
};

Status read_members(const tinygltf::Model& model, const tinygltf::BufferView& view,
                    const tinygltf::Value& ext, const std::string& who, Compressed& c) {
    if (!member(ext, "buffer", -1, c.source) || !member(ext, "byteOffset", 0, c.offset) ||
        !member(ext, "byteLength", -1, c.length) ||
        !member(ext, "byteStride", -1, c.stride) || !member(ext, "count", -1, c.count))
        return Error{who +
                     ": needs integer buffer, byteLength, byteStride and count, and "
                     "a non-negative byteOffset"};
    c.mode = text_member(ext, "mode", "");
    c.filter = text_member(ext, "filter", "NONE");
    if (size_t(c.source) >= model.buffers.size() ||
        uint64_t(c.offset) + uint64_t(c.length) >
            model.buffers[size_t(c.source)].data.size())
        return Error{who + ": its data (buffer " + std::to_string(c.source) + ", bytes " +
                     std::to_string(c.offset) + " + " + std::to_string(c.length) +
                     ") lie outside the buffers"};
    if (size_t(c.source) == size_t(view.buffer) &&
        uint64_t(c.offset) < view.byteOffset + view.byteLength &&
        view.byteOffset < uint64_t(c.offset) + uint64_t(c.length))
        return Error{who + ": its data overlap the bytes they decode to"};
    if (uint64_t(c.count) * uint64_t(c.stride) != uint64_t(view.byteLength))
        return Error{who + ": count " + std::to_string(c.count) + " x byteStride " +
                     std::to_string(c.stride) + " is not the bufferView's byteLength " +
                     std::to_string(view.byteLength)};
    return {};
}

// The mode, the stride and the filter fit together.
Status check_mode(const Compressed& c, const std::string& who) {
    if (c.attributes() ? c.stride == 0 || c.stride > 256 || c.stride % 4 != 0
        : (c.triangles() || c.indices()) ? c.stride != 2 && c.stride != 4
                                         : true)
        return Error{
            who + ": mode '" + c.mode + "' with byteStride " + std::to_string(c.stride) +
            " (ATTRIBUTES takes a multiple of 4 up to 256, TRIANGLES and INDICES 2 "
            "or 4)"};
    if (c.triangles() && c.count % 3 != 0)
        return Error{who + ": TRIANGLES with a count of " + std::to_string(c.count) +
                     ", not a multiple of 3"};
    const bool filter_fits =
        c.filter == "NONE" ||
        (c.filter == "OCTAHEDRAL" && (c.stride == 4 || c.stride == 8)) ||
        (c.filter == "QUATERNION" && c.stride == 8) || c.filter == "EXPONENTIAL";
    if (!filter_fits || (c.filter != "NONE" && !c.attributes()))
        return Error{who + ": filter '" + c.filter + "' cannot apply to mode '" + c.mode +
                     "' with byteStride " + std::to_string(c.stride)};
    return {};
}

// Decodes one bufferView in place, then undoes its filter.
Status decode_view(tinygltf::Model& model, const Job& job) {
    const tinygltf::BufferView& view = model.bufferViews[job.view];
    const std::string who =
        label("bufferView", int(job.view), view.name) + ": " + kMeshopt;
    Compressed c;
    if (Status s = read_members(model, view, *job.ext, who, c); !s)
        return s;
    if (Status s = check_mode(c, who); !s)
        return s;
    unsigned char* out = model.buffers[size_t(view.buffer)].data.data() + view.byteOffset;
    const unsigned char* in = model.buffers[size_t(c.source)].data.data() + c.offset;
    const size_t count = size_t(c.count), stride = size_t(c.stride);
    const int status =
        c.attributes()
            ? meshopt_decodeVertexBuffer(out, count, stride, in, size_t(c.length))
        : c.triangles()
            ? meshopt_decodeIndexBuffer(out, count, stride, in, size_t(c.length))
            : meshopt_decodeIndexSequence(out, count, stride, in, size_t(c.length));
    if (status != 0)
        return Error{who + ": its data do not decode (meshoptimizer: " +
                     std::to_string(status) + ")"};
    if (c.filter == "OCTAHEDRAL")
        meshopt_decodeFilterOct(out, count, stride);
    else if (c.filter == "QUATERNION")
        meshopt_decodeFilterQuat(out, count, stride);
    else if (c.filter == "EXPONENTIAL")
        meshopt_decodeFilterExp(out, count, stride);
    return {};
}

} // namespace

Status decode_meshopt(tinygltf::Model& model, MemoryBudget& budget) {
    std::vector<Job> jobs;
    std::vector<uint64_t> needed;
    if (Status s = find_jobs(model, jobs, needed); !s || jobs.empty())
        return s;
    if (Status s = make_room(model, needed, budget); !s)
        return s;
    for (const Job& job : jobs)
        if (Status s = decode_view(model, job); !s)
            return s;
    return {};
}

} // namespace pixent::gltf
