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

} // namespace

Status decode_meshopt(tinygltf::Model& model, MemoryBudget& budget) {
    // The bytes each buffer must hold for the bufferViews decoded into it
    std::vector<uint64_t> needed(model.buffers.size(), 0);
    struct Job {
        size_t view;
        const tinygltf::Value* ext;
    };
    std::vector<Job> jobs;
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
    if (jobs.empty())
        return {};
    // Room for the decoded bytes: a fallback buffer has none of its own (the rewrite
    // gave it a placeholder), another must already hold them
    for (size_t b = 0; b < model.buffers.size(); ++b) {
        std::vector<unsigned char>& data = model.buffers[b].data;
        if (needed[b] <= data.size())
            continue;
        if (is_fallback(model.buffers[b])) {
            if (Status s = budget.reserve(needed[b], 1,
                                          label("buffer", int(b), model.buffers[b].name) +
                                              " (decoded from " + kMeshopt + ")");
                !s)
                return s;
            data.assign(size_t(needed[b]), 0);
        } else
            return Error{label("buffer", int(b), model.buffers[b].name) + ": holds " +
                         std::to_string(data.size()) + " bytes, its " + kMeshopt +
                         " bufferViews decode to " + std::to_string(needed[b])};
    }
    for (const Job& job : jobs) {
        const tinygltf::BufferView& view = model.bufferViews[job.view];
        const tinygltf::Value& ext = *job.ext;
        const std::string who =
            label("bufferView", int(job.view), view.name) + ": " + kMeshopt;
        int64_t source = -1, offset = 0, length = 0, stride = 0, count = 0;
        if (!member(ext, "buffer", -1, source) || !member(ext, "byteOffset", 0, offset) ||
            !member(ext, "byteLength", -1, length) ||
            !member(ext, "byteStride", -1, stride) || !member(ext, "count", -1, count))
            return Error{who +
                         ": needs integer buffer, byteLength, byteStride and count, and "
                         "a non-negative byteOffset"};
        const std::string mode = text_member(ext, "mode", "");
        const std::string filter = text_member(ext, "filter", "NONE");
        if (size_t(source) >= model.buffers.size() ||
            uint64_t(offset) + uint64_t(length) >
                model.buffers[size_t(source)].data.size())
            return Error{who + ": its data (buffer " + std::to_string(source) +
                         ", bytes " + std::to_string(offset) + " + " +
                         std::to_string(length) + ") lie outside the buffers"};
        if (size_t(source) == size_t(view.buffer) &&
            uint64_t(offset) < view.byteOffset + view.byteLength &&
            view.byteOffset < uint64_t(offset) + uint64_t(length))
            return Error{who + ": its data overlap the bytes they decode to"};
        if (uint64_t(count) * uint64_t(stride) != uint64_t(view.byteLength))
            return Error{who + ": count " + std::to_string(count) + " x byteStride " +
                         std::to_string(stride) + " is not the bufferView's byteLength " +
                         std::to_string(view.byteLength)};
        const bool attributes = mode == "ATTRIBUTES";
        const bool triangles = mode == "TRIANGLES", indices = mode == "INDICES";
        if (attributes               ? stride == 0 || stride > 256 || stride % 4 != 0
            : (triangles || indices) ? stride != 2 && stride != 4
                                     : true)
            return Error{
                who + ": mode '" + mode + "' with byteStride " + std::to_string(stride) +
                " (ATTRIBUTES takes a multiple of 4 up to 256, TRIANGLES and INDICES 2 "
                "or 4)"};
        if (triangles && count % 3 != 0)
            return Error{who + ": TRIANGLES with a count of " + std::to_string(count) +
                         ", not a multiple of 3"};
        const bool filter_fits =
            filter == "NONE" ||
            (filter == "OCTAHEDRAL" && (stride == 4 || stride == 8)) ||
            (filter == "QUATERNION" && stride == 8) || filter == "EXPONENTIAL";
        if (!filter_fits || (filter != "NONE" && !attributes))
            return Error{who + ": filter '" + filter + "' cannot apply to mode '" + mode +
                         "' with byteStride " + std::to_string(stride)};
        unsigned char* out =
            model.buffers[size_t(view.buffer)].data.data() + view.byteOffset;
        const unsigned char* in = model.buffers[size_t(source)].data.data() + offset;
        const int status =
            attributes  ? meshopt_decodeVertexBuffer(out, size_t(count), size_t(stride),
                                                     in, size_t(length))
            : triangles ? meshopt_decodeIndexBuffer(out, size_t(count), size_t(stride),
                                                    in, size_t(length))
                        : meshopt_decodeIndexSequence(out, size_t(count), size_t(stride),
                                                      in, size_t(length));
        if (status != 0)
            return Error{who + ": its data do not decode (meshoptimizer: " +
                         std::to_string(status) + ")"};
        if (filter == "OCTAHEDRAL")
            meshopt_decodeFilterOct(out, size_t(count), size_t(stride));
        else if (filter == "QUATERNION")
            meshopt_decodeFilterQuat(out, size_t(count), size_t(stride));
        else if (filter == "EXPONENTIAL")
            meshopt_decodeFilterExp(out, size_t(count), size_t(stride));
    }
    return {};
}

} // namespace pixent::gltf
